#!/bin/bash
# SLURM batch script: the collision-outcome maps of docs/COLLISION_MAP.md. MAP selects which:
#
#   MAP=two_bodies (default): the two-body map (jobs/map_two_bodies.toml): the 1 mm dust aggregate into a target
#     of the same dust, size ratio 1, 2, 4, 8 and flat x relative speed 0.1, 0.2, 0.5, 1, 2, 5 m/s = 30 cases, for
#     each of phi 0.15 / 0.35 x b/(R1+R2) 0 / 0.5: four maps of 30 cases (120 in all), each in its own folder.
#     `sbatch --array=0-3 jobs/slurm_collision_map.sh` runs the four side by side (array task k: phi = PHIS[k / 2],
#     b = BS[k % 2]); without an array the job runs them one after the other.
#   MAP=wall / MAP=plate: the aggregate onto the wall (jobs/map_aggregate_wall.toml) or the glass plate
#     (jobs/map_aggregate_plate.toml): 8 impact speeds (0.05-10 m/s) x 4 filling factors (0.15-0.45) = 32 cases.
#
# PER_RADIUS: particles per radius of the projectile (spacing = 0.5 mm / PER_RADIUS; both bodies of the two-body
# map at that spacing). Default 4 for two_bodies (the scene's own, 251 particles in the projectile), 20 for
# wall/plate (the seed's resolution, 33,371 particles). At 4 per radius no outcome is converged (docs/COLLISION_MAP.md,
# "Resolution"). One MPI rank per case: `map` splits COMM_WORLD into min(ranks, cases left) groups of contiguous
# ranks; each group runs the cases k = group, group + groups, ... (give more ranks than cases for several ranks
# per case, at a parallel efficiency not measured on this problem).
#
# Cost. EXTRAPOLATED, not run as a whole: a case costs c N^(4/3) CPU-s (N the particles of both bodies; the
# map's own ETA weight), c = 2.4e-4 .. 1.5e-3 s from the 6 two-body cases measured at 4 per radius, phi 0.15,
# head-on, 0.2-3 m/s, size ratio 1 and 2 (2.3-16.9 CPU-s a case, 62 CPU-s for the 6 on one rank of a shared
# 2-core machine; docs/COLLISION_MAP.md "Two bodies"). Speeds of 0.1 and 5 m/s and b = 0.5 were not measured
# (slow cases run longer to their cap, fast ones take shorter steps: the wall maps' 10 m/s cases grew faster than
# N^(4/3)). Particles (projectile + target) and CPU per case, one rank:
#
#   per radius | ratio 1        | ratio 2          | ratio 4             | ratio 8               | flat (4 x 4 x 2 mm)
#   4          | 502: 1-6 s     | 2,354: 8-47 s    | 17,322: 2-11 min    | 137,310: 0.5-3 h      | 18,764: 2-12 min
#   6          | 1,790: 5-33 s  | 8,018: 0.6-4 min | 58,642: 9-57 min    | 463,646: 2.4-15 h     | 60,920: 10-60 min
#   8          | 4,206: 16-100 s| 19,174: 2-13 min | 139,162: 0.5-3 h    | 1,100,014: 8-47 h     | 141,528: 0.5-3 h
#   10         | 8,278: 1-4 min | 37,510: 5-31 min | 271,870: 1.2-7 h    | 2,147,750: 18-116 h   | 273,140: 1.2-7 h
#   20         | 66,742: 0.2-1 h| 301,102: 1.3-8 h | 2,176,982: 19-117 h | 17,188,666: 300-1,800 h| 2,132,972: 18-114 h
#
# The 120 cases at 4 per radius: 13-81 CPU-h, of which size ratio 8 is 11-71 (24 cases of 0.5-3 h each); ratio 4
# and flat 1.5-9.5, ratios 1 and 2 0.06-0.35. So: on a 2-core machine ratios 1 and 2 at 4 per radius take
# minutes to ~20 min (and up to 8 per radius, 0.9-6 CPU-h, a few hours), ratio 4 and flat at 4 per radius a few
# hours; ratio 8 needs this cluster script even at 4 per radius (one rank per case: ~3 h wall for a 30-case map
# on 30 ranks, the slowest case). At 6 per radius the map is 65-410 CPU-h, its ratio-8 cases 2.4-15 h each (give
# --time=16:00:00); at 8-10 per radius ratios 4, 8 and flat need several ranks per case (a ratio-8 case is 1-2
# million particles, 8-116 CPU-h); at 20 per radius ratio 8 (17 million particles, ~300-1,800 CPU-h a case) is not
# affordable, and ratio 4 and flat (2 million, ~20-120 CPU-h a case) only with many ranks per case. The memory
# of the large cases was not measured.
#
# A killed map (time limit, node failure) resumes case by case: submit the same script again with the same MAP,
# PER_RADIUS and OUT; every finished case (OUT/.../case_NNN/outcome.json) is kept and only the others run (a case
# that was running starts again from t = 0).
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
MAP=${MAP:-two_bodies}
case "$MAP" in
    two_bodies) PER_RADIUS=${PER_RADIUS:-4} ;;
    wall|plate) PER_RADIUS=${PER_RADIUS:-20} ;;
    *) echo "MAP=$MAP: allowed two_bodies, wall, plate" >&2; exit 2 ;;
esac
SPACING=$(awk -v n="$PER_RADIUS" 'BEGIN { if (n + 0 <= 0) exit 1; printf "%.17g", 0.5e-3 / n }') \
    || { echo "PER_RADIUS=$PER_RADIUS: allowed a number > 0 (particles per radius)" >&2; exit 2; }
OUT=${OUT:-runs/collision_map_${MAP}_${PER_RADIUS}R}
JOB=${SLURM_JOB_ID:-local}

if [ "$MAP" = two_bodies ]; then
    RES=(--set bodies.projectile.spacing=$SPACING --set bodies.target.spacing=$SPACING)
    python -m mpisph run jobs/map_two_bodies.toml "${RES[@]}" --max-steps 1 --out "runs/warmup-$JOB" --quiet
    GRID=(--vary size_ratio=1,2,4,8,flat --vary relative_speed=0.1,0.2,0.5,1,2,5)
    PHIS=(0.15 0.35)
    BS=(0 0.5)
    if [ -n "${SLURM_ARRAY_TASK_ID:-}" ]; then
        PAIRS=("${SLURM_ARRAY_TASK_ID}")
    else
        PAIRS=(0 1 2 3)
    fi
    for k in "${PAIRS[@]}"; do
        phi=${PHIS[$((k / 2))]}
        b=${BS[$((k % 2))]}
        srun python -m mpisph map jobs/map_two_bodies.toml "${GRID[@]}" --set phi=$phi --set impact_parameter=$b \
            "${RES[@]}" --out "$OUT/phi${phi}_b${b}"
    done
else
    RES=(--set bodies.aggregate.spacing=$SPACING)
    python -m mpisph run jobs/map_aggregate_$MAP.toml "${RES[@]}" --max-steps 1 --out "runs/warmup-$JOB" --quiet
    # Cost at 20 per radius, extrapolated from single cases measured at 4-10 per radius (docs/COLLISION_MAP.md,
    # "Cost"): ~0.5-0.7 CPU-h for a 0.2 m/s case, ~1.2 CPU-h for a 1 m/s one, 0.7-4 CPU-h for a 10 m/s one; the
    # whole map ~25-55 CPU-h, wall time that of the slowest case, up to ~4-5 h.
    GRID=(--vary impact_speed=0.05,0.1,0.2,0.5,1,2,5,10 --vary materials.dust.phi0=0.15,0.25,0.35,0.45)
    srun python -m mpisph map jobs/map_aggregate_$MAP.toml "${GRID[@]}" "${RES[@]}" --out "$OUT"
fi
