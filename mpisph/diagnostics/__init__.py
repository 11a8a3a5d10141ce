"""Scene diagnostics, sampled after every step on all ranks (collective exact sums, rank independent) and summarised in
`summary.json` with units in the key names.

- `bounce` (seed 5.1.1): projectile centre-of-mass velocity along the wall normal; contact while any of its
  particles is within 2 h of the wall plane; coefficient of restitution e = -v_n(after) / v_n(before);
  contact time; largest filling factor reached.
- `penetration` (seed 4.1-4.3, eq. 11-13): the projectile's lowest point against the target's initial top surface;
  intrusion depth D = largest depth of the projectile centre of mass below its position at first contact,
  stopping time T = time from first contact to the first moment the centre-of-mass velocity turns upward (or
  the end of the run); the normalised deceleration curve h'(t') is recorded for comparison with -sin(t' pi/2).
- `fragmentation` (seed 5.1.2): at the end, the projectile mass within 2 h of the target (stuck) and the mass
  distribution of fragments (connected sets of projectile particles within kernel support of each other).
- `outcome` (`python -m mpisph map`, docs/COLLISION_MAP.md): the collision outcome of any projectile on a wall,
  plate or second body -- sticking, bouncing (e), mass transfer, fragmentation with partial sticking, or undecided
  -- from the bounce and fragmentation definitions; checked during a run by the map's stop rule.
"""
from __future__ import annotations

from .bodies import Body, gid_range  # noqa: F401
from .bounce import Bounce
from .fragmentation import Fragmentation
from .penetration import Penetration

KINDS = {"bounce": Bounce, "penetration": Penetration, "fragmentation": Fragmentation}


def for_scene(scene: dict):
    """The diagnostics factory of the scene's [diagnostics] kind, or None."""
    return KINDS.get(scene["diagnostics"]["kind"])


def series_of(diag) -> dict:
    """The diagnostic's time series as {column: numpy array} (its `series()`), {} for none or a diagnostic
    without one."""
    return diag.series() if diag is not None and hasattr(diag, "series") else {}
