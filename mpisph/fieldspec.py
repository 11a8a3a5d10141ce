"""What a per-particle field is (`FieldSpec`): declared by the core (`mpisph.particles`) and by each effect
(`mpisph.effects.Effect.field_specs`)."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class FieldSpec:
    """What a field is: `shape` is 'scalar', 'vector' (d) or 'tensor' (d x d); `unit` is SI."""

    name: str
    shape: str
    dtype: str
    unit: str
    description: str
