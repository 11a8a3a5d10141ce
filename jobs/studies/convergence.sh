#!/bin/bash
# Convergence and speed ladders on today's parameter set (docs/ACCURACY.md, "On today's physics"):
#   bounce      the default scene (wall bounce) at 4, 6, 8, 10 particles per radius, fixed h and h following rho;
#   two_body    two aggregates at 0.4 m/s at 4, 6, 8 per radius, fixed and density-following h;
#   speed       e against impact speed, wall (0.05-2 m/s) and two bodies (relative 0.1-2 m/s), 6 per radius.
# Each is one `python -m mpisph study` (study.csv with e, contact time, max phi, compacted mass and CPU seconds).
# Expected cost on 2 cores (2 ranks, cases side by side): bounce ~3 min, two_body ~4 min, speed ~4 min.
#
# Usage: jobs/studies/convergence.sh [OUT_DIR] [bounce|two_body|speed ...]   (default: all three)
#   PYTHON=.venv/bin/python MPIRUN=".venv/bin/mpiexec -n 2" jobs/studies/convergence.sh runs/convergence
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
OUT=${1:-runs/studies/convergence}
shift || true
WHICH=${*:-bounce two_body speed}
PY=${PYTHON:-python}
RUN=${MPIRUN:-}
export NUMBA_NUM_THREADS=${NUMBA_NUM_THREADS:-1}
for w in $WHICH; do
  case $w in
    bounce)
      $RUN $PY -m mpisph study "$ROOT/jobs/default.toml" --out "$OUT/bounce" --set output.every_time=0 \
        --vary bodies.aggregate.spacing=1.25e-4,8.333333333333333e-5,6.25e-5,5e-5 \
        --vary effects.variable_h=false,true --lab coefficient_of_restitution=0.2 ;;
    two_body)
      $RUN $PY -m mpisph study "$ROOT/jobs/two_aggregates.toml" --out "$OUT/two_body" --set output.every_time=0 \
        --vary "bodies.upper.spacing,bodies.lower.spacing=[1.25e-4,1.25e-4],[8.333333333333333e-5,8.333333333333333e-5],[6.25e-5,6.25e-5]" \
        --vary effects.variable_h=false,true --lab coefficient_of_restitution=0.2 ;;
    speed)
      $RUN $PY -m mpisph study "$ROOT/jobs/default.toml" --out "$OUT/speed_wall" --set output.every_time=0 \
        --set scene.t_end=8e-3 \
        --vary "bodies.aggregate.velocity=[0,0,-0.05],[0,0,-0.1],[0,0,-0.2],[0,0,-0.5],[0,0,-1.0],[0,0,-2.0]" \
        --lab coefficient_of_restitution=0.2
      $RUN $PY -m mpisph study "$ROOT/jobs/two_aggregates.toml" --out "$OUT/speed_two_body" --set output.every_time=0 \
        --set scene.t_end=8e-3 \
        --vary "bodies.upper.velocity,bodies.lower.velocity=[[0,0,-0.05],[0,0,0.05]],[[0,0,-0.2],[0,0,0.2]],[[0,0,-0.5],[0,0,0.5]],[[0,0,-1.0],[0,0,1.0]]" \
        --lab coefficient_of_restitution=0.2 ;;
    *) echo "convergence.sh: unknown ladder $w (bounce, two_body, speed)" >&2; exit 2 ;;
  esac
done
