#!/bin/bash
# Convergence and speed ladders on today's parameter set: every figure of docs/ACCURACY.md, "On today's physics",
# and of its bead table ("Density-following h"). Each ladder is one `python -m mpisph study` per scene (study.csv
# with the diagnostics, steps and CPU seconds of every case; the cases run side by side on the ranks given):
#   bounce         the default scene (wall bounce, 0.2 m/s) at 4, 6, 8, 10 particles per radius, fixed h and h
#                  following rho; metric e (the 20 per radius rung is `bouncing_aggregate`, 796 CPU-s x 2 ranks);
#   two_body       two aggregates at 0.4 m/s at 4, 6, 8 per radius, fixed and density-following h (20 per radius:
#                  `two_aggregates_seed`, 2,032 CPU-s x 2 ranks);
#   speed          e against impact speed, wall (0.05-2 m/s) and two bodies (each 0.05-1 m/s), 6 per radius;
#   bead           the 2D bead drop (jobs/bead_drop_2d_reduced.toml, rigid bead, 6 x 4 mm block), dust and bead
#                  spacing varied together, 107.2, 80.4, 53.6 um = 4x, 3x, 2x the seed's 26.8 um, fixed and
#                  density-following h; metric deceleration_rms_vs_sine_law (study.csv also has D, T, eq. 12/13,
#                  max phi and the compacted volumes, 2D and revolved). BEAD_1X=1 adds the seed's resolution,
#                  jobs/bead_drop_2d_rigid.toml (65,708 particles, 8 x 5 mm block), fixed and density-following h;
#   fragmentation  the 8.4 m/s fragmentation, calibrated set (jobs/fragmentation.toml) and shifted set
#                  (jobs/fragmentation_shifted.toml), at 5, 7.5, 10, 12.5 particles per radius, fixed and
#                  density-following h
#                  (bodies.aggregate.spacing = 0.5 mm / n), to 2 ms; metric sticking_mass_fraction against the
#                  lab's ~0.1. (The 5 per radius figures of docs/ACCURACY.md were run to 1 ms: FRAG_T_END=1e-3
#                  FRAG_PER_RADIUS=5.)
# Expected cost on 2 cores (2 ranks, cases side by side; CPU-s of the cases measured on this project's machine):
#   bounce ~3 min, two_body ~4 min, speed ~4 min, bead ~5 min (470 CPU-s: 20/43/120 fixed, 34/77/173 h following
#   rho at 4x/3x/2x), fragmentation ~40 min (calibrated 65/330/1,190 CPU-s at 7.5/10/12.5, shifted
#   132/~600/804; 5 per radius a few tens); BEAD_1X=1 ~1 h more (1,151 CPU-s x 2 ranks with fixed h on 2 ranks;
#   here each case runs on one rank, the density-following case ~1.4-1.8x the fixed one).
#
# Usage: jobs/studies/convergence.sh [OUT_DIR] [bounce|two_body|speed|bead|fragmentation ...]
#        (default: bounce two_body speed bead fragmentation)
#   PYTHON=.venv/bin/python MPIRUN=".venv/bin/mpiexec -n 2" jobs/studies/convergence.sh runs/convergence
#   PYTHON=.venv/bin/python MPIRUN=".venv/bin/mpiexec -n 2" jobs/studies/convergence.sh runs/convergence bead
#   BEAD_SPACINGS=107.2e-6 H_MODES=false jobs/studies/convergence.sh /tmp/conv bead   # the 4x rung only, ~20 CPU-s
#   BEAD_1X=1 MPIRUN=".venv/bin/mpiexec -n 2" jobs/studies/convergence.sh runs/convergence bead   # with the 1x rung
# Subsets and options (environment):
#   H_MODES          effects.variable_h values of bounce, two_body, bead and fragmentation (default false,true)
#   BEAD_SPACINGS    bead rungs in m, coarse to fine (default 107.2e-6,80.4e-6,53.6e-6)
#   BEAD_1X=1        also the seed's resolution (OUT_DIR/bead_1x)
#   FRAG_PER_RADIUS  fragmentation rungs in particles per radius (default 5,7.5,10,12.5)
#   FRAG_SETS        fragmentation scenes (default "fragmentation fragmentation_shifted")
#   FRAG_T_END       fragmentation end time in s (default 2e-3)
# Then: python jobs/studies/convergence_plots.py --study bead=OUT_DIR/bead [--study bead=OUT_DIR/bead_1x] ...
# draws error against CPU from these folders (docs/ACCURACY.md, "Error against cost").
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
OUT=${1:-runs/studies/convergence}
shift || true
WHICH=${*:-bounce two_body speed bead fragmentation}
PY=${PYTHON:-python}
RUN=${MPIRUN:-}
H_MODES=${H_MODES:-false,true}
BEAD_SPACINGS=${BEAD_SPACINGS:-107.2e-6,80.4e-6,53.6e-6}
FRAG_PER_RADIUS=${FRAG_PER_RADIUS:-5,7.5,10,12.5}
FRAG_SETS=${FRAG_SETS:-fragmentation fragmentation_shifted}
FRAG_T_END=${FRAG_T_END:-2e-3}
export NUMBA_NUM_THREADS=${NUMBA_NUM_THREADS:-1}
for w in $WHICH; do
  case $w in
    bounce)
      $RUN $PY -m mpisph study "$ROOT/jobs/default.toml" --out "$OUT/bounce" --set output.every_time=0 \
        --vary bodies.aggregate.spacing=1.25e-4,8.333333333333333e-5,6.25e-5,5e-5 \
        --vary effects.variable_h=$H_MODES --lab coefficient_of_restitution=0.2 ;;
    two_body)
      $RUN $PY -m mpisph study "$ROOT/jobs/two_aggregates.toml" --out "$OUT/two_body" --set output.every_time=0 \
        --vary "bodies.upper.spacing,bodies.lower.spacing=[1.25e-4,1.25e-4],[8.333333333333333e-5,8.333333333333333e-5],[6.25e-5,6.25e-5]" \
        --vary effects.variable_h=$H_MODES --lab coefficient_of_restitution=0.2 ;;
    speed)
      $RUN $PY -m mpisph study "$ROOT/jobs/default.toml" --out "$OUT/speed_wall" --set output.every_time=0 \
        --set scene.t_end=8e-3 \
        --vary "bodies.aggregate.velocity=[0,0,-0.05],[0,0,-0.1],[0,0,-0.2],[0,0,-0.5],[0,0,-1.0],[0,0,-2.0]" \
        --lab coefficient_of_restitution=0.2
      $RUN $PY -m mpisph study "$ROOT/jobs/two_aggregates.toml" --out "$OUT/speed_two_body" --set output.every_time=0 \
        --set scene.t_end=8e-3 \
        --vary "bodies.upper.velocity,bodies.lower.velocity=[[0,0,-0.05],[0,0,0.05]],[[0,0,-0.2],[0,0,0.2]],[[0,0,-0.5],[0,0,0.5]],[[0,0,-1.0],[0,0,1.0]]" \
        --lab coefficient_of_restitution=0.2 ;;
    bead)
      pairs=$(echo "$BEAD_SPACINGS" | sed -E 's/([^,]+)/[\1,\1]/g')   # dust and bead spacing together: [a,a],...
      $RUN $PY -m mpisph study "$ROOT/jobs/bead_drop_2d_reduced.toml" --out "$OUT/bead" --set output.every_time=0 \
        --vary "bodies.dust.spacing,bodies.bead.spacing=$pairs" \
        --vary effects.variable_h=$H_MODES --metric deceleration_rms_vs_sine_law
      if [[ ${BEAD_1X:-0} == 1 ]]; then
        $RUN $PY -m mpisph study "$ROOT/jobs/bead_drop_2d_rigid.toml" --out "$OUT/bead_1x" --set output.every_time=0 \
          --vary effects.variable_h=$H_MODES --metric deceleration_rms_vs_sine_law
      fi ;;
    fragmentation)
      spacings=$(echo "$FRAG_PER_RADIUS" | tr ',' '\n' | awk 'NF { printf "%s%.16g", (n++ ? "," : ""), 0.5e-3 / $1 }')
      for job in $FRAG_SETS; do
        $RUN $PY -m mpisph study "$ROOT/jobs/$job.toml" --out "$OUT/$job" --set output.every_time=0 \
          --set scene.t_end=$FRAG_T_END --vary bodies.aggregate.spacing=$spacings \
          --vary effects.variable_h=$H_MODES --lab sticking_mass_fraction=0.1 --metric sticking_mass_fraction
      done ;;
    *) echo "convergence.sh: unknown ladder $w (bounce, two_body, speed, bead, fragmentation)" >&2; exit 2 ;;
  esac
done
