"""A scene: read from TOML (or built in Python, `mpisph.app.api`), checked, its bodies' shapes, lattices and
initial fields resolved into particles.

- `reader`: scene files, defaults, validation, `--set` overrides, TOML out;
- `checks`: cross-key checks and warnings of a resolved scene;
- `shapes`: every body shape and lattice kind: keys, lattice, volume, extent, gaps, particle count;
- `geometry`: the initial particle set of the scene's bodies;
- `initial_fields`: initial filling-factor fields (a random field, a measured map).
"""
