"""`python -m mpisph.diagnostics bounce OUT.png RUN_DIR [RUN_DIR ...]`: compare the bounce.csv of several runs
(e.g. the cases of a resolution study) in one PNG."""
import sys

from .bounce import compare_runs


def main(argv: list[str]) -> int:
    if len(argv) < 3 or argv[0] != "bounce":
        print(__doc__.strip(), file=sys.stderr)
        return 2
    compare_runs(argv[2:], argv[1])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
