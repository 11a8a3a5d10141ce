#!/bin/bash
# Study: the glass bead's material in the 2D bead drop (seed 4.1): elastic Murnaghan glass with the seed's
# K0 = 5e9 Pa (mu = 2.5e9 Pa), a 100x softer elastic glass (K0 = 5e7, mu = 2.5e7 Pa, as
# jobs/bead_drop_2d_soft_glass.toml) and a rigid bead (as jobs/bead_drop_2d_reduced.toml); reference: rigid.
# Seed 4.1: "the exact choice of the bulk modulus K0 and the Murnaghan exponent n does not have significant
# effects" -- the three should agree in penetration depth and stopping time.
# Scene: jobs/bead_drop_2d_reduced.toml (4x the seed's spacing, 6 x 4 mm^2 block, ~2,500 particles).
# Metric: penetration_depth_m (also stopping_time_s, max_filling_factor); results: docs/validation_bead.md.
# Expected cost on 1 core: the rigid case ~2.6 min CPU (2,478 particles, 8,130 steps; docs/validation_bead.md);
# the soft glass needs ~5x the steps (~15 min), K0 = 5e9 ~60x (glass P-wave speed 1.9 km/s instead of the
# dust's 30-90 m/s: ~3 h CPU) -- run it with mpirun -n 3 so the slow case does not hold up the others.
#
# Usage: jobs/studies/bead_glass.sh [OUT_DIR] [more study options, e.g. --set numerics.courant=0.2]
#   SPACING=26.8e-6 jobs/studies/bead_glass.sh   # seed resolution (add --set bodies.dust.size=[8e-3,5e-3] ...)
#   mpirun -n 3 jobs/studies/bead_glass.sh OUT   # the cases run side by side, one rank group each
#   PYTHON=.venv/bin/python jobs/studies/bead_glass.sh
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
OUT=runs/studies/bead_glass
if [[ $# -gt 0 && $1 != -* ]]; then OUT=$1; shift; fi
SPACING=${SPACING:-107.2e-6}   # lattice spacing of dust and bead (m); the seed's is 26.8e-6
CASES="[false,5e9,2.5e9],[false,5e7,2.5e7],[true,5e9,2.5e9]"   # (rigid, K0 Pa, mu Pa) per case, rigid last
export NUMBA_NUM_THREADS=${NUMBA_NUM_THREADS:-1}
exec ${PYTHON:-python} -m mpisph study "$ROOT/jobs/bead_drop_2d_reduced.toml" \
  --vary "materials.glass.rigid,materials.glass.K0,materials.glass.mu=$CASES" \
  --set bodies.dust.spacing=$SPACING --set bodies.bead.spacing=$SPACING \
  --metric penetration_depth_m \
  --out "$OUT" "$@"
