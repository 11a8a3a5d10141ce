"""Scene files (TOML) shipped with mpisph: `mpisph.jobs.path(name)` finds one by name, `scene_file(job)` resolves
what a command was given (a file, a shipped scene's name, or nothing for the default scene), `shipped()` lists
them with their one-line descriptions."""
import codecs
import difflib
import tomllib
from pathlib import Path

DIR = Path(__file__).resolve().parent
#: the scene `python -m mpisph` runs without a JOB
DEFAULT = "default"
#: the first bytes of every HDF5 file (a snapshot)
HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


def names() -> list[str]:
    """The shipped scenes' names, sorted."""
    return sorted(q.stem for q in DIR.glob("*.toml"))


def path(name: str) -> Path:
    """Return the path of the shipped scene `name` (with or without `.toml`)."""
    p = DIR / (name if name.endswith(".toml") else name + ".toml")
    if not p.is_file():
        raise FileNotFoundError(f"no shipped scene {name!r}; known: {', '.join(names())}")
    return p


def shipped() -> list[tuple[str, str]]:
    """(name, one line) of every shipped scene, sorted by name: its scene.description, else its first comment
    line (the comments go on mid-sentence, the description is written as the scene's one-line summary)."""
    out = []
    for name in names():
        text = path(name).read_text(encoding="utf-8")
        line = str(tomllib.loads(text).get("scene", {}).get("description", ""))
        if not line:
            line = next((c.lstrip("#").strip() for c in text.splitlines() if c.startswith("#")), "")
        out.append((name, line))
    return out


def _not_text(p: Path) -> str | None:
    """Why the file `p` is not a text scene (an HDF5 file, binary data), or None when its start reads as UTF-8."""
    with open(p, "rb") as f:
        head = f.read(8192)
    if head.startswith(HDF5_SIGNATURE):
        return "an HDF5 file, e.g. a snapshot"
    try:
        codecs.getincrementaldecoder("utf-8")().decode(head, final=False)  # a character cut at 8 KiB is fine
    except UnicodeDecodeError:
        return "binary, not UTF-8 text"
    return "binary, not UTF-8 text" if b"\x00" in head else None


def _error(message: str):
    from ..errors import ConfigError  # imported here: path() works without the rest of the package
    return ConfigError(message)


def scene_file(job: str | None) -> Path:
    """The scene file a command names: None is the default scene, an existing file is taken as given (relative to
    the working directory), else a bare name (no folder; `.toml` optional) is a shipped scene from any directory.

    Raises mpisph.errors.ConfigError (one line) when it is neither, or when it is a folder or a binary file (a
    run's output folder or snapshot: those continue with --resume DIR); a misspelt name gets the closest shipped one.
    """
    if job is None:
        return path(DEFAULT)
    p = Path(job)
    if p.is_file():
        why = _not_text(p)
        if why is not None:
            raise _error(f"JOB {job!r} is not a TOML scene file ({why}); to continue a run use --resume DIR")
        return p
    if p.suffix in ("", ".toml") and "/" not in job:
        try:
            return path(job)
        except FileNotFoundError:
            pass
    if p.is_dir():
        raise _error(f"JOB {job!r} is a folder, not a TOML scene file; to continue a run use --resume DIR")
    close = difflib.get_close_matches(p.stem if p.suffix == ".toml" else p.name, names(), n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    raise _error(f"scene {job!r} not found (a TOML file, or one of the shipped scenes in jobs/){hint}")
