"""Scene files (TOML) shipped with mpisph: `mpisph.jobs.path(name)` finds one by name, `scene_file(job)` resolves
what a command was given (a file, a shipped scene's name, or nothing for the default scene)."""
from pathlib import Path

DIR = Path(__file__).resolve().parent
#: the scene `python -m mpisph` runs without a JOB
DEFAULT = "default"


def path(name: str) -> Path:
    """Return the path of the shipped scene `name` (with or without `.toml`)."""
    p = DIR / (name if name.endswith(".toml") else name + ".toml")
    if not p.is_file():
        known = sorted(q.stem for q in DIR.glob("*.toml"))
        raise FileNotFoundError(f"no shipped scene {name!r}; known: {', '.join(known)}")
    return p


def scene_file(job: str | None) -> Path:
    """The scene file a command names: None is the default scene, an existing file is taken as given (relative to
    the working directory), else a bare name (no folder; `.toml` optional) is a shipped scene from any directory.

    Raises mpisph.materials.ConfigError (one line) when it is neither.
    """
    if job is None:
        return path(DEFAULT)
    p = Path(job)
    if p.is_file():
        return p
    if p.suffix in ("", ".toml") and "/" not in job:
        try:
            return path(job)
        except FileNotFoundError:
            pass
    from ..materials import ConfigError
    raise ConfigError(f"scene {job!r} not found (a TOML file, or one of the shipped scenes in jobs/)")
