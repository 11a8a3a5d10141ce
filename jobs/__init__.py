"""Scene files (TOML) shipped with mpisph; `mpisph.jobs.path(name)` finds one by name."""
from pathlib import Path

DIR = Path(__file__).resolve().parent


def path(name: str) -> Path:
    """Return the path of the shipped scene `name` (with or without `.toml`)."""
    p = DIR / (name if name.endswith(".toml") else name + ".toml")
    if not p.is_file():
        known = sorted(q.stem for q in DIR.glob("*.toml"))
        raise FileNotFoundError(f"no shipped scene {name!r}; known: {', '.join(known)}")
    return p
