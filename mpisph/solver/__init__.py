"""The local solver: particles stepped through the effects' pipeline (no MPI; the domain is handed in).

- `simulation`: one run's state and the step loop (`Simulation.run`), built in stages (compile, particles,
  decomposition); `stop`: the stop rules;
- `pipeline`: the scene's enabled effects, fields and stage arrays; `pair_loop` and `loop_compiler`: the compiled
  pair loop; `local_solver`: one evaluation's stages;
- `neighbours` (Verlet lists, half lists), `walls` (mirror images), `rigid`, `timestep`, `integrators`;
- `particles`: the struct of arrays and the field declarations; `domain`: the serial domain and the contract the
  MPI one (`mpisph.decomposition`) keeps; `memory_estimate`: what a run will hold per rank.
"""
