#!/usr/bin/env bash
# Cost of the CFD-DEM spouted bed in developed spouting (issue 11).
#
#   bench/spout_step.sh [full|quick]      # default full; SEGMENT_S=0.02 U=16
#
# full:  the 400 g bed at full scale (29,399 spheres of 2.93 mm, the shipped
#        geometry, measured set and contact stiffness, Gidaspow, laminar,
#        fluid step = 5 DEM steps of 1e-5 s);
# quick: the same command's --quick bed (8,711 parcels of 1.5 d).
# Steps (each reused from bench/work/spout_<mode>/ when present):
#  1. fill: `demcal fill` of the load (a static bed);
#  2. develop: `demcal spout --protocol falling --u-high U` held at U for
#     DEVELOP_S simulated seconds (default 0.25 s full, 0.3 s quick) from the
#     static bed, stopped with a checkpoint: developed spouting at U;
#  3. measure: a copy of that checkpoint resumed for SEGMENT_S simulated
#     seconds (default 0.02 s = 400 fluid steps full scale), REPS times;
#     the segment's timings.json gives the split.
# Prints as its last line (contract, ../shared/design.md 6a):
#   cfd_dem_wall_s_per_simulated_s=X dem=..% gas=..% drag=..% mapping=..% ...
# SPOUT_ARGS: extra `demcal spout` options for the timed segment (e.g.
# "--dem-skin-m 3e-4" to compare list skins). COUPLING_INTERVAL=N: develop
# and time with `--coupling-interval N` (a checkpoint keeps its interval, so
# this develops its own state, in bench/work/spout_<mode>_ci<N>/, from the
# default folder's fill when there is one). Needs an otherwise idle
# machine (the script prints `uptime`).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
MODE=${1:-full}
BUILD=${BUILD_DIR:-$ROOT/build}
BIN=$BUILD/demcal
U=${U:-16}
SEGMENT_S=${SEGMENT_S:-0.02}
REPS=${REPS:-1}
THREADS=${OMP_NUM_THREADS:-2}
# OMP_WAIT_POLICY: passive unless set; set and empty (`OMP_WAIT_POLICY= bench/spout_step.sh`)
# leaves libgomp's default (spin a while, then sleep).
export OMP_NUM_THREADS=$THREADS
if [[ -z ${OMP_WAIT_POLICY+set} ]]; then export OMP_WAIT_POLICY=passive
elif [[ -z $OMP_WAIT_POLICY ]]; then unset OMP_WAIT_POLICY; fi
PARAMS=$ROOT/experiments_data/parameter_sets/measured.toml
WORK=$ROOT/bench/work/spout_$MODE
CI_ARGS=()
BED_ARGS=()
if [[ -n ${COUPLING_INTERVAL:-} ]]; then
  CI_ARGS=(--coupling-interval "$COUPLING_INTERVAL")
  [[ -f $WORK/develop/bed_checkpoint.h5 ]] && BED_ARGS=(--bed "$WORK/develop/bed_checkpoint.h5")
  WORK=${WORK}_ci$COUPLING_INTERVAL
fi
mkdir -p "$WORK"
[[ -x $BIN ]] || { cmake -S "$ROOT" -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null; cmake --build "$BUILD" --target demcal -j2; }

case $MODE in
  full)  QUICK=(); DEVELOP_S=${DEVELOP_S:-0.25}; FILL_ARGS=(--load-g 400) ;;
  quick) QUICK=(--quick); DEVELOP_S=${DEVELOP_S:-0.3}; FILL_ARGS=() ;;
  *) echo "spout_step.sh: mode must be full or quick" >&2; exit 2 ;;
esac

# 1+2: the developed state (the spout command fills into its folder when no --bed is given)
DEV=$WORK/develop
if [[ ! -f $DEV/spout_checkpoint.state.json ]]; then
  echo "== developing spouting at U = $U m/s for $DEVELOP_S s ($MODE)" >&2
  "$BIN" spout "${QUICK[@]}" --load-g 400 --params "$PARAMS" --protocol falling --u-high "$U" --u-low $((U - 1)) \
    --hold 10 --start-time 0 --stop-at "$DEVELOP_S" --checkpoint-every 0 --no-fields --no-plots \
    ${CI_ARGS[@]+"${CI_ARGS[@]}"} ${BED_ARGS[@]+"${BED_ARGS[@]}"} --out "$DEV" >&2 ||
    [[ $? == 3 ]]  # 3: stopped as asked, checkpoint written
fi

# 3: timed segments from the developed state
echo "== uptime before: $(uptime)" >&2
best=""
for rep in $(seq 1 "$REPS"); do
  SEG=$WORK/segment
  rm -rf "$SEG"
  cp -r "$DEV" "$SEG"
  t0=$(date +%s.%N)
  "$BIN" spout "${QUICK[@]}" --load-g 400 --params "$PARAMS" --protocol falling --u-high "$U" --u-low $((U - 1)) \
    --hold 10 --start-time 0 --stop-at "$(python3 -c "print($DEVELOP_S + $SEGMENT_S)")" --checkpoint-every 0 \
    --no-fields --no-plots --log-every 0.01 ${CI_ARGS[@]+"${CI_ARGS[@]}"} ${BED_ARGS[@]+"${BED_ARGS[@]}"} ${SPOUT_ARGS:-} \
    --resume --out "$SEG" >"$SEG/log.txt" 2>&1 || [[ $? == 3 ]]
  t1=$(date +%s.%N)
  line=$(python3 - "$SEG/timings.json" "$SEGMENT_S" "$t0" "$t1" "$MODE" "$THREADS" <<'EOF'
import json, sys
t = json.load(open(sys.argv[1]))
seg = float(sys.argv[2]); cmd = float(sys.argv[4]) - float(sys.argv[3])
parts = {k: t[k] for k in ("dem_s", "gas_solve_s", "drag_s", "mapping_s")}
loop = sum(parts.values())
share = {k: 100.0 * v / loop for k, v in parts.items()}
print(f"cfd_dem_wall_s_per_simulated_s={loop / seg:.1f} dem={share['dem_s']:.1f}% gas={share['gas_solve_s']:.1f}% "
      f"drag={share['drag_s']:.1f}% mapping={share['mapping_s']:.1f}% "
      f"ms_per_fluid_step={1e3 * loop / t['fluid_steps']:.2f} fluid_steps={t['fluid_steps']} "
      f"command_wall_s={cmd:.1f} mode={sys.argv[5]} threads={sys.argv[6]}" +
      "".join(f" gas_{k}_ms={1e3 * t['gas_' + k + '_s'] / t['fluid_steps']:.2f}"
              for k in ("predictor", "matrix", "pressure_solve", "projection") if 'gas_' + k + '_s' in t))
EOF
)
  line="$line omp_wait_policy=${OMP_WAIT_POLICY:-default} coupling_interval=${COUPLING_INTERVAL:-default}"
  echo "   rep $rep: $line" >&2
  v=${line#cfd_dem_wall_s_per_simulated_s=}; v=${v%% *}
  if [[ -z $best ]] || python3 -c "import sys; sys.exit(0 if $v < ${best%% *} else 1)"; then best="$v $line"; fi
done
echo "== uptime after: $(uptime)" >&2
echo "${best#* }"
