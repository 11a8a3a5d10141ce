"""The cases of a study: `--vary KEY=V1,V2,...` parsed, the grid of --set overrides, and a summary's numbers by
dotted name (`mpisph.app.study`, `mpisph.app.converge`)."""
from __future__ import annotations

import itertools
import math

from ..errors import ConfigError


def parse_vary(items: list[str]) -> list[tuple[str, list[str]]]:
    """`key=v1,v2,...`, or keys varied together: `k1,k2=[a1,a2],[b1,b2]` (one bracketed tuple per case)."""
    out = []
    for it in items:
        if "=" not in it:
            raise ConfigError(f"--vary {it!r}: expected section.key=v1,v2,...")
        key, vals = it.split("=", 1)
        values = [v.strip() for v in _split_values(vals)]
        if not values or any(v == "" for v in values):
            raise ConfigError(f"--vary {it!r}: give at least one value (comma separated)")
        n_keys = len(key.split(","))
        if n_keys > 1 and any(not (v.startswith("[") and v.endswith("]"))
                              or len(_split_values(v[1:-1])) != n_keys for v in values):
            raise ConfigError(f"--vary {it!r}: {n_keys} keys varied together take one [v1,...,v{n_keys}] "
                              f"per case, e.g. k1,k2=[1,2],[3,4]")
        out.append((key.strip(), values))
    return out


def _split_values(text: str) -> list[str]:
    """Split on commas outside brackets, so list values like [0,0,-0.2] stay whole."""
    parts, depth, cur = [], 0, ""
    for ch in text:
        depth += ch == "["
        depth -= ch == "]"
        if ch == "," and depth == 0:
            parts.append(cur)
            cur = ""
        else:
            cur += ch
    parts.append(cur)
    return parts


def vary_keys(vary: list[tuple[str, list[str]]]) -> list[str]:
    """The scene keys a study varies, keys varied together listed one by one."""
    return [k.strip() for key, _ in vary for k in key.split(",")]


def cases(vary: list[tuple[str, list[str]]]) -> list[list[str]]:
    """Every combination as a list of --set overrides."""
    def settings(key: str, value: str) -> list[str]:
        keys = [k.strip() for k in key.split(",")]
        vals = [value] if len(keys) == 1 else [v.strip() for v in _split_values(value[1:-1])]
        return [f"{k}={v}" for k, v in zip(keys, vals)]
    keys = [k for k, _ in vary]
    return [[kv for k, v in zip(keys, combo) for kv in settings(k, v)]
            for combo in itertools.product(*[vs for _, vs in vary])]


def numeric_leaves(d: dict, prefix: str = "") -> dict[str, float]:
    out = {}
    for k, v in (d or {}).items():
        if isinstance(v, bool) or v is None:
            continue
        if isinstance(v, (int, float)) and math.isfinite(v):
            out[prefix + k] = float(v)
        elif isinstance(v, dict):
            out.update(numeric_leaves(v, prefix + k + "."))
    return out


def parse_lab(items: list[str]) -> dict[str, float]:
    """`--lab DIAGNOSTIC=VALUE` items as {diagnostic: lab figure}."""
    lab = {}
    for item in items:
        k, _, v = item.partition("=")
        try:
            lab[k] = float(v)
        except ValueError:
            raise ConfigError(f"--lab {item!r}: expected DIAGNOSTIC=number") from None
    return lab
