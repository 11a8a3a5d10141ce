#!/bin/bash
# SLURM batch script: the collision-outcome map (docs/COLLISION_MAP.md) at the seed's resolution, 20 particles per
# radius (33,371 particles at any filling factor): 8 impact speeds (0.05-10 m/s) x 4 filling factors (0.15-0.45)
# = 32 cases, one MPI rank per case (the cases are independent: `map` splits COMM_WORLD into one group per case,
# in contiguous blocks of ranks; give RANKS_PER_CASE > 1 ranks for shorter cases at an unmeasured parallel
# efficiency).
#
# Cost, extrapolated from single cases measured at 4-10 per radius (docs/COLLISION_MAP.md, "Cost"): ~0.5-0.7
# CPU-h for a 0.2 m/s case, ~1.2 CPU-h for a 1 m/s one, 0.7-4 CPU-h for a 10 m/s one; the whole map ~25-55
# CPU-h. With one rank per case the wall time is that of the slowest case, up to ~4-5 h; the limit leaves room. A map that
# hits the limit is restartable: submit the same script again (same OUT), the finished cases are kept and only
# the others run (a case that was running restarts from its beginning).
#
# Adapt the partition, the account and the environment to your cluster.
#SBATCH --job-name=mpisph-map
#SBATCH --nodes=1
#SBATCH --ntasks=32
#SBATCH --cpus-per-task=1
#SBATCH --time=08:00:00
#SBATCH --output=mpisph-map-%j.log
set -euo pipefail
export NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1
# numba compiles once into a shared cache; warm it on one rank before the parallel start
export NUMBA_CACHE_DIR=${NUMBA_CACHE_DIR:-$PWD/.numba_cache}
source .venv/bin/activate   # an environment with mpi4py built against the cluster's MPI: pip install --no-binary mpi4py mpi4py
SPACING=2.5e-5              # radius / 20: the seed's resolution (1.25e-4 = 4 per radius, the demo map)
OUT=${OUT:-runs/collision_map_20R}
GRID=(--vary impact_speed=0.05,0.1,0.2,0.5,1,2,5,10 --vary materials.dust.phi0=0.15,0.25,0.35,0.45)
python -m mpisph run jobs/map_aggregate_wall.toml --set bodies.aggregate.spacing=$SPACING --max-steps 1 \
    --out "runs/warmup-$SLURM_JOB_ID" --quiet
srun python -m mpisph map jobs/map_aggregate_wall.toml "${GRID[@]}" --set bodies.aggregate.spacing=$SPACING \
    --out "$OUT"
# the glass-plate target (adhesive, no-slip, contact viscosity) is the same map on jobs/map_aggregate_plate.toml
# (OUT=runs/collision_map_plate_20R, same cost)
