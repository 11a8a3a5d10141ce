"""Initial filling-factor fields of a body: a function of position, so that a body is the same aggregate at every
resolution and on any rank count (every rank evaluates it at its own positions; nothing depends on particle
indices or on the order of the draw).

Two sources, one interface (`value(x) -> phi`, x in m, phi dimensionless):

- `GaussianField(mean, std, correlation_length, seed)`: a homogeneous Gaussian random field with covariance
  std^2 exp(-r^2 / (2 l^2)), l the correlation length (m). It is the sum of M random Fourier modes (spectral
  representation, Shinozuka & Deodatis 1991):
      phi(x) = mean + std sqrt(2/M) sum_m cos(k_m . x + theta_m),  k_m ~ N(0, I / l^2),  theta_m ~ U(0, 2 pi),
  the k_m and theta_m drawn once from `seed` (numpy's PCG64). Its covariance is exactly the Gaussian one in the
  ensemble mean; one draw's one-point distribution tends to a normal one as M grows (M = 1024: the fourth moment
  within a few per cent of 3 std^4). The field is smooth on the scale l: resolved where l >= 2-3 h.
- `GridField(values, origin, spacing)`: a measured profile (a micro-CT map, a compaction profile) on a regular
  grid (values[i, j(, k)] at origin + (i, j(, k)) spacing, m), interpolated multilinearly, constant beyond the
  grid's edge. A scene stores it as a data file (.npz) that its TOML names.

`clip` keeps phi inside the range a material can hold; the count of clipped particles is reported by the caller.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numba import njit

#: Fourier modes of a Gaussian field: enough that one draw's one-point distribution is close to normal
MODES = 1024


@njit(cache=True)
def _fourier_sum(x, k, theta):
    """sum_m cos(k_m . x_i + theta_m) for each row x_i (m), k (M, d) in 1/m, theta (M,) in rad."""
    n, d = x.shape
    out = np.zeros(n)
    for i in range(n):
        s = 0.0
        for m in range(k.shape[0]):
            a = theta[m]
            for c in range(d):
                a += k[m, c] * x[i, c]
            s += math.cos(a)
        out[i] = s
    return out


@dataclass(frozen=True)
class GaussianField:
    """A Gaussian random filling-factor field (module docstring); lengths in m."""

    mean: float
    std: float
    correlation_length: float
    seed: int = 0
    modes: int = MODES

    def __post_init__(self):
        for key, val, ok, allowed in (
                ("std", self.std, self.std >= 0 and math.isfinite(self.std), "a finite number >= 0"),
                ("correlation_length", self.correlation_length,
                 self.correlation_length > 0 and math.isfinite(self.correlation_length), "a length > 0 (m)"),
                ("seed", self.seed, isinstance(self.seed, int) and not isinstance(self.seed, bool) and self.seed >= 0,
                 "a whole number >= 0"),
                ("modes", self.modes, isinstance(self.modes, int) and self.modes >= 1, "a whole number >= 1")):
            if not ok:
                raise ValueError(f"phi_field.{key} = {val!r}: allowed {allowed}")

    def _modes(self, dim: int):
        rng = np.random.Generator(np.random.PCG64(self.seed))
        k = rng.standard_normal((self.modes, dim)) / self.correlation_length
        theta = rng.uniform(0.0, 2.0 * math.pi, self.modes)
        return k, theta

    def value(self, x: np.ndarray) -> np.ndarray:
        """phi at positions x (n, d), m."""
        x = np.ascontiguousarray(x, dtype=np.float64)
        if self.std == 0.0:
            return np.full(len(x), float(self.mean))
        k, theta = self._modes(x.shape[1])
        return self.mean + self.std * math.sqrt(2.0 / self.modes) * _fourier_sum(x, k, theta)


@dataclass(frozen=True)
class GridField:
    """A filling-factor map on a regular grid, interpolated multilinearly (module docstring); lengths in m."""

    values: np.ndarray = field(repr=False)
    origin: tuple
    spacing: float

    def __post_init__(self):
        v = np.asarray(self.values, dtype=np.float64)
        if v.ndim not in (2, 3) or min(v.shape) < 2:
            raise ValueError(f"phi_field values: shape {v.shape}: allowed a 2D or 3D grid with >= 2 points a side")
        if not np.all(np.isfinite(v)):
            raise ValueError("phi_field values: allowed finite filling factors only")
        if len(self.origin) != v.ndim:
            raise ValueError(f"phi_field.origin = {list(self.origin)}: allowed {v.ndim} numbers (the grid's dimension)")
        if not (self.spacing > 0 and math.isfinite(self.spacing)):
            raise ValueError(f"phi_field.spacing = {self.spacing!r}: allowed a length > 0 (m)")
        object.__setattr__(self, "values", v)

    def value(self, x: np.ndarray) -> np.ndarray:
        """phi at positions x (n, d), m: multilinear between grid points, the edge value beyond the grid."""
        v = self.values
        d = v.ndim
        if x.shape[1] != d:
            raise ValueError(f"phi_field: a {d}D grid for a {x.shape[1]}D scene")
        u = (np.asarray(x, dtype=np.float64) - np.asarray(self.origin, dtype=np.float64)) / self.spacing
        u = np.clip(u, 0.0, np.array(v.shape, dtype=np.float64) - 1.0)
        lo = np.minimum(np.floor(u).astype(np.int64), np.array(v.shape) - 2)
        w = u - lo
        out = np.zeros(len(x))
        for corner in range(2 ** d):
            bits = [(corner >> a) & 1 for a in range(d)]
            weight = np.ones(len(x))
            for a, b in enumerate(bits):
                weight *= w[:, a] if b else 1.0 - w[:, a]
            out += weight * v[tuple(lo[:, a] + b for a, b in enumerate(bits))]
        return out

    def save(self, path: str | Path) -> Path:
        """Write the grid as an .npz data file (values, origin, spacing); atomic (a temporary file renamed), so
        ranks that write the same file at once leave it whole."""
        path = Path(path)
        path = path if path.suffix == ".npz" else path.with_name(path.name + ".npz")
        tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}.npz")
        np.savez(tmp, values=self.values, origin=np.asarray(self.origin, dtype=np.float64),
                 spacing=np.float64(self.spacing))
        os.replace(tmp, path)
        return path

    @classmethod
    def load(cls, path: str | Path) -> "GridField":
        try:
            with np.load(path) as f:
                return cls(f["values"], tuple(float(o) for o in f["origin"]), float(f["spacing"]))
        except FileNotFoundError:
            raise ValueError(f"phi_field.file = {str(path)!r}: no such file") from None
        except (KeyError, OSError, ValueError) as e:
            raise ValueError(f"phi_field.file = {str(path)!r}: not a grid data file (values, origin, spacing): "
                             f"{e}") from None


def clip(phi: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, int]:
    """(phi clipped to [lo, hi], the number of values that were outside)."""
    out = np.clip(phi, lo, hi)
    return out, int(np.count_nonzero(out != phi))
