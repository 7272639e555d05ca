#!/usr/bin/env bash
# DEM throughput of demcal against LIGGGHTS-PUBLIC 3.8.0, side by side in one
# run (issue 11). The benchmark that counts is the random bed of
# ../shared/bench/liggghts/pour_random.in; the lattice bed of settle.in is the
# second line.
#
#   bench/compare_liggghts.sh                   # REPS=3 STEPS=5000 BEDS="random lattice"
#   REPS=5 BEDS=random bench/compare_liggghts.sh
#
# Per bed:
#  (a) makes the bed in LIGGGHTS once (pour_random.in: 150,000 steps, about
#      30 min on one core; settle.in: about 5 min), reused from bench/work/;
#  (b) exports the settled state at full precision: positions, radii,
#      velocities, angular velocities (write_dump), and the contact history:
#      the tangential springs of every particle pair (compute pair/gran/local
#      id history) and of every wall contact (compute wall/gran/local), so
#      that demcal starts from exactly the bed LIGGGHTS continues from;
#  (c) runs bench.in's model for STEPS steps: LIGGGHTS on 1 process and on 2
#      (mpirun -np 2, `processors 2 1 1`), demcal (build-bench/
#      bench_settled_bed) on 1 and 2 OpenMP threads, interleaved L1 D1 L2 D2
#      per repetition; best of REPS;
#  (d) physics check: kinetic energy and bed height of both codes after the
#      run; table; bench/results/compare_liggghts_<bed>.json.
# Prints as its last line (contract, ../shared/design.md 6a):
#   speedup_vs_liggghts 1t=X 2t=Y     (LIGGGHTS time / demcal time, random bed)
# BASE_EXE=path: also time an earlier bench_settled_bed build (before/after);
# BASE_ARGS: its options (default: DEMCAL_ARGS), so that BASE_EXE set to the
# same binary with other options times a variant side by side.
# DEMCAL_ARGS: extra bench_settled_bed options for the demcal runs (e.g.
# "--sort-every 1000": sorted by position every 1,000 steps, as LIGGGHTS'
# default atom_modify sort does).
# Needs an otherwise idle machine: a figure taken while anything else runs is
# not a figure (the script prints `uptime` before and after).
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
source "$ROOT/bench/liggghts_start_state.sh"
REF=${LIGGGHTS_REF:-$ROOT/../shared/bench/liggghts}
WORK=$ROOT/bench/work
RESULTS=$ROOT/bench/results
BUILD=${BUILD_DIR:-$ROOT/build-bench}
BENCH_EXE=$BUILD/bench_settled_bed
STEPS=${STEPS:-5000}
REPS=${REPS:-3}
BEDS=${BEDS:-random lattice}
MPIRUN=(mpirun --allow-run-as-root -np 2)

# ---- what it needs (Debian packages), and the demcal benchmark binary
need=()
for p in liggghts openmpi-bin python3; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || need+=("$p")
done
if [[ ${#need[@]} -gt 0 ]]; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq && apt-get install -y -qq --no-install-recommends "${need[@]}"
fi
if [[ ! -x $BENCH_EXE || ${REBUILD:-1} == 1 ]]; then
  cmake -S "$ROOT" -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release -DDEMCAL_BUILD_TESTS=OFF >/dev/null
  cmake --build "$BUILD" --target bench_settled_bed -j2 >/dev/null
fi
mkdir -p "$WORK" "$RESULTS"

DUMP_COLS="id x y z radius vx vy vz omegax omegay omegaz"
DUMP_FMT='modify format "%d %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g"'
loop_time() { sed -n 's/^Loop time of \([0-9.eE+-]*\) on .*/\1/p' "$1" | tail -1; }
demcal_loop() { python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["loop_s"])' "$1"; }

run_bed() {  # $1 = random | lattice
  local bed=$1 dir=$WORK/$1 restart
  mkdir -p "$dir"
  cd "$dir"
  case $bed in
    random) restart=random.restart
            [[ -f $restart ]] || { echo "== pouring the random bed in LIGGGHTS (pour_random.in, ~30 min)"; \
              cp "$REF/pour_random.in" . ; liggghts -in pour_random.in -log pour.log -echo none >pour.out; } ;;
    lattice) restart=settled.restart
            [[ -f $restart ]] || { echo "== settling the lattice bed in LIGGGHTS (settle.in, ~5 min)"; \
              cp "$REF/settle.in" . ; liggghts -in settle.in -log settle.log -echo none >settle.out; } ;;
  esac
  # bench.in's model on this bed, without its run line.
  grep -v '^run ' "$REF/bench.in" | sed "s/^read_restart .*/read_restart $restart/" >model.in
  if [[ ! -f start.dump || ! -f pair_history.txt || ! -f wall_history.txt ]]; then
    liggghts_export_start_state  # bench/liggghts_start_state.sh
  fi
  for np in 1 2; do
    if [[ $np == 2 ]]; then sed 's/^units si$/units si\nprocessors 2 1 1/' model.in >bench_np2.in; else cp model.in bench_np1.in; fi
    {
      echo "run $STEPS"
      echo "write_dump all custom liggghts_final_np$np.dump $DUMP_COLS $DUMP_FMT"
    } >>bench_np$np.in
  done
  local hist_args=(--contacts pair_history.txt --wall-contacts wall_history.txt ${DEMCAL_ARGS:-})
  UPTIME_BEFORE=$(uptime)
  echo "== $bed bed, uptime before: $UPTIME_BEFORE"
  : >times.txt
  for rep in $(seq 1 "$REPS"); do
    OMP_NUM_THREADS=1 liggghts -in bench_np1.in -log none -echo none >liggghts_np1.out
    echo "liggghts 1 $(loop_time liggghts_np1.out)" | tee -a times.txt
    OMP_NUM_THREADS=1 "$BENCH_EXE" --dump start.dump "${hist_args[@]}" --steps "$STEPS" --out demcal_final_t1.dump >demcal_t1.json
    echo "demcal 1 $(demcal_loop demcal_t1.json)" | tee -a times.txt
    OMP_NUM_THREADS=1 "${MPIRUN[@]}" liggghts -in bench_np2.in -log none -echo none >liggghts_np2.out
    echo "liggghts 2 $(loop_time liggghts_np2.out)" | tee -a times.txt
    OMP_NUM_THREADS=2 "$BENCH_EXE" --dump start.dump "${hist_args[@]}" --steps "$STEPS" --out demcal_final_t2.dump >demcal_t2.json
    echo "demcal 2 $(demcal_loop demcal_t2.json)" | tee -a times.txt
    if [[ -n ${BASE_EXE:-} ]]; then  # an earlier demcal build, for a before/after figure in the same run
      for t in 1 2; do
        # shellcheck disable=SC2086
        OMP_NUM_THREADS=$t "$BASE_EXE" --dump start.dump --contacts pair_history.txt --wall-contacts wall_history.txt \
          ${BASE_ARGS-${DEMCAL_ARGS:-}} --steps "$STEPS" >base_t$t.json
        echo "base $t $(demcal_loop base_t$t.json)" | tee -a times.txt
      done
    fi
  done
  UPTIME_AFTER=$(uptime)
  echo "== uptime after: $UPTIME_AFTER"
  BED=$bed UPTIME_BEFORE=$UPTIME_BEFORE UPTIME_AFTER=$UPTIME_AFTER STEPS=$STEPS REPS=$REPS RESULTS=$RESULTS \
    GIT_REV=$(git -C "$ROOT" rev-parse --short HEAD 2>/dev/null || echo "?") python3 "$ROOT/bench/compare_liggghts_analyse.py"
  cd "$ROOT"
}

for bed in $BEDS; do run_bed "$bed"; done
python3 - "$RESULTS" <<'EOF'
import json, os, sys
path = os.path.join(sys.argv[1], "compare_liggghts_random.json")
if os.path.exists(path):
    r = {row["workers"]: row for row in json.load(open(path))["results"]}
    print(f"speedup_vs_liggghts 1t={r[1]['speedup_liggghts_over_demcal']:.2f} 2t={r[2]['speedup_liggghts_over_demcal']:.2f}")
else:
    print("speedup_vs_liggghts 1t=nan 2t=nan  (random bed not run: BEDS must include random)")
EOF
