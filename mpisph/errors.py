"""Bad input (`ConfigError`), and the one way an error becomes one line of text: the command line, the MPI entry guard
(`mpisph.decomposition.errors.run_guarded`), the snapshot reader and writers, `convert`, `render` and `study`.

No MPI and no I/O here, so every layer can import it (README, Layout: the layers).
"""
from __future__ import annotations

class ConfigError(ValueError):
    """Bad scene input: the message names the key, the value and what is allowed (one line)."""


#: longest message printed; the rest is cut (MPISPH_TRACEBACK=1 prints the whole traceback)
MAX_CHARS = 1000


def _speaks_for_itself(exc: BaseException) -> bool:
    """Messages the code wrote for the user: its own exception classes (ConfigError, SnapshotError, StepCollapse,
    NonFiniteError, ...), ValueError, OSError (FileNotFoundError: 'no shipped scene ...') and `sys.exit("...")`.
    Anything else (KeyError 'x', a library's RuntimeError) needs its type to be understood."""
    own = type(exc).__module__.split(".")[0] == "mpisph"
    return own or isinstance(exc, (ValueError, OSError, SystemExit))


def one_line(exc: BaseException) -> str:
    """The message of `exc` on one line: whitespace (newlines included) collapsed to single spaces, behind the
    exception's type unless the message speaks for itself (see `_speaks_for_itself`), at most MAX_CHARS long;
    the type alone when there is no message."""
    text = " ".join(str(exc).split())
    if not text:
        return type(exc).__name__
    if not _speaks_for_itself(exc):
        text = f"{type(exc).__name__}: {text}"
    if len(text) > MAX_CHARS:
        text = text[:MAX_CHARS - 4].rstrip() + " ..."
    return text


def error_line(exc: BaseException, rank: int | None = None) -> str:
    """'mpisph: error: <one_line(exc)>', or 'mpisph: error (rank R): ...' for an error of one rank only."""
    where = "" if rank is None else f" (rank {rank})"
    return f"mpisph: error{where}: {one_line(exc)}"


class SceneWarning(UserWarning):
    """A scene that may not be what the user meant (one line, naming the bodies)."""
