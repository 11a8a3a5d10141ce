"""Columns of numbers as a CSV file with comment lines: what the calibration and the diagnostics write."""
from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np


def write_csv(path: str | Path, columns: Mapping[str, Sequence], comments: Sequence[str] = ()) -> Path:
    """Write `columns` (equal lengths) as CSV with '# ' comment lines first; floats with 10 significant digits."""
    path = Path(path)
    names = list(columns)
    data = [np.asarray(columns[k]) for k in names]
    n = {len(d) for d in data}
    if len(n) > 1:
        raise ValueError(f"columns of unequal length: {dict(zip(names, map(len, data)))}")
    lines = [f"# {c}" for c in comments] + [",".join(names)]
    for i in range(n.pop() if n else 0):
        lines.append(",".join(f"{d[i]:.10g}" if np.issubdtype(d.dtype, np.floating) else str(d[i]) for d in data))
    path.write_text("\n".join(lines) + "\n")
    return path
