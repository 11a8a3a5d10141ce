#!/bin/bash
# Study: resolution of the 2D bead drop (seed 4.1): dust and bead lattice spacing varied together,
# 107.2, 80.4, 53.6 um = 4x, 3x, 2x the seed's 26.8 um (2,478 / 4,410 / ~9,900 particles); reference: the finest.
# Scene: jobs/bead_drop_2d_reduced.toml (rigid bead, 6 x 4 mm^2 block, 0.65 m/s; the bead centre stays at
# 0.78 mm, so the finer lattices start with a slightly wider gap: a longer free flight, the same impact).
# Metric: penetration_depth_m (also stopping_time_s, max_filling_factor); results: docs/validation_bead.md
# (4x and 3x measured there: D 0.766 / 0.809 mm, T 2.32 / 2.45 ms).
# Expected cost on 1 core: ~2.6 min CPU at 4x, 7.0 min at 3x (measured, docs/validation_bead.md), ~20 min at 2x
# (particles x steps ~ (1/spacing)^3 in 2D); the seed's 26.8 um ~3 h -- a cluster job
# (SPACINGS=53.6e-6,37.9e-6,26.8e-6 mpirun -n 3).
#
# Usage: jobs/studies/bead_resolution.sh [OUT_DIR] [more study options, e.g. --set numerics.courant=0.2]
#   SPACINGS=107.2e-6,53.6e-6 jobs/studies/bead_resolution.sh   # another ladder (coarse to fine)
#   mpirun -n 3 jobs/studies/bead_resolution.sh OUT              # the cases run side by side
#   PYTHON=.venv/bin/python jobs/studies/bead_resolution.sh
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
OUT=runs/studies/bead_resolution
if [[ $# -gt 0 && $1 != -* ]]; then OUT=$1; shift; fi
SPACINGS=${SPACINGS:-107.2e-6,80.4e-6,53.6e-6}   # lattice spacings (m), coarse to fine (the last is the reference)
PAIRS=$(echo "$SPACINGS" | sed -E 's/([^,]+)/[\1,\1]/g')   # dust and bead spacing together: [a,a],[b,b],...
export NUMBA_NUM_THREADS=${NUMBA_NUM_THREADS:-1}
exec ${PYTHON:-python} -m mpisph study "$ROOT/jobs/bead_drop_2d_reduced.toml" \
  --vary "bodies.dust.spacing,bodies.bead.spacing=$PAIRS" \
  --metric penetration_depth_m \
  --out "$OUT" "$@"
