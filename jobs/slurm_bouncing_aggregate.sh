#!/bin/bash
# SLURM batch script: the seed's full-resolution bouncing aggregate (jobs/bouncing_aggregate.toml, 33,371
# particles). Adapt the partition, the account and the environment to your cluster.
#
# How many ranks: about one per 15,000 particles. Each rank also holds ghosts, a halo of the search reach
# (2.73 spacings at h/dx = 1.3) around its domain: about 0.63 ghosts per owned particle at 30,000 particles per
# rank, growing as (particles per rank)^(-1/3) (benchmarks/README.md, `bench scaling`: the weak-scaling model and
# its measured costs), so ~0.8 at 15,000 and ~2.4 at 500. Below ~5,000 per rank the ranks mostly exchange and evaluate
# ghosts. This scene: 2 ranks (the measured run: 15 minutes for 8,572 steps on 2 cores).
#SBATCH --job-name=mpisph-bounce
#SBATCH --nodes=1
#SBATCH --ntasks-per-node=2
#SBATCH --cpus-per-task=1
#SBATCH --time=01:00:00
#SBATCH --output=mpisph-bounce-%j.log
set -euo pipefail
export NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1
# numba compiles once into a shared cache; warm it on one rank before the parallel start
export NUMBA_CACHE_DIR=${NUMBA_CACHE_DIR:-$PWD/.numba_cache}
source .venv/bin/activate   # an environment with mpi4py built against the cluster's MPI: pip install --no-binary mpi4py mpi4py
python -m mpisph run jobs/bouncing_aggregate.toml --max-steps 1 --out "runs/warmup-$SLURM_JOB_ID" --quiet
OUT=${OUT:-runs/bouncing_aggregate}  # one folder per run: a resubmitted job resumes it
# a resubmitted job continues where the last one stopped (README, "Restarting after a time limit")
if compgen -G "$OUT/snap_*.h5" > /dev/null; then
    srun python -m mpisph run --resume "$OUT"
else
    srun python -m mpisph run jobs/bouncing_aggregate.toml --out "$OUT"
fi
python -m mpisph convert "$OUT"
