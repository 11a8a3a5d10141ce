#!/bin/bash
# SLURM batch script: the seed's full-resolution bouncing aggregate (jobs/bouncing_aggregate.toml, ~33,400
# particles) on 64 MPI ranks. Adapt the partition, the account and the environment to your cluster.
#SBATCH --job-name=mpisph-bounce
#SBATCH --nodes=2
#SBATCH --ntasks-per-node=32
#SBATCH --cpus-per-task=1
#SBATCH --time=12:00:00
#SBATCH --output=mpisph-bounce-%j.log
set -euo pipefail
export NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1
# numba compiles once into a shared cache; warm it on one rank before the parallel start
export NUMBA_CACHE_DIR=${NUMBA_CACHE_DIR:-$PWD/.numba_cache}
source .venv/bin/activate   # an environment with mpi4py built against the cluster's MPI: pip install --no-binary mpi4py mpi4py
python -m mpisph run jobs/bouncing_aggregate.toml --max-steps 1 --out "runs/warmup-$SLURM_JOB_ID" --quiet
OUT=runs/bouncing_aggregate-$SLURM_JOB_ID
srun python -m mpisph run jobs/bouncing_aggregate.toml --out "$OUT"
# restart after a time-out: srun python -m mpisph run --resume "$OUT"
python -m mpisph convert "$OUT"
