#!/usr/bin/env bash
# Time per particle-step of demcal's DEM from about 1,000 to 300,000 spheres
# in the same kind of random bed (issue 11, target 3: within 30 % over the
# range). Needs the random bed of bench/compare_liggghts.sh
# (bench/work/random/start.dump and its contact histories).
#
#   bench/scaling.sh            # THREADS="1 2" STEPS=400
#   DEMCAL_ARGS="--sort-every 1000" bench/scaling.sh   # extra bench_settled_bed options
#
# Beds: cores of the random bed cut at radius R (the spheres within R of the
# axis, in a cylinder of radius R: 1k, 3k, 10k spheres), the whole bed
# (29,776), and the whole bed stacked K times in one taller cylinder with a
# 1 mm gap between copies (K = 3, 10: 89k and 298k). The same packing, the
# same contacts per sphere; the cut cores have more wall contacts per sphere.
# Prints a table: particles, threads, ms per step, ns per particle-step and
# the ratio to the 29,776-sphere bed. Needs an otherwise idle machine.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
BUILD=${BUILD_DIR:-$ROOT/build-bench}
EXE=$BUILD/bench_settled_bed
DIR=$ROOT/bench/work/random
STEPS=${STEPS:-400}
THREADS=${THREADS:-1 2}
[[ -f $DIR/start.dump ]] || { echo "scaling.sh: run bench/compare_liggghts.sh first (needs $DIR/start.dump)" >&2; exit 2; }
if [[ ! -x $EXE ]]; then
  cmake -S "$ROOT" -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release -DDEMCAL_BUILD_TESTS=OFF >/dev/null
  cmake --build "$BUILD" --target bench_settled_bed -j2 >/dev/null
fi
cd "$DIR"
echo "== uptime before: $(uptime)"
CASES=("--core-radius-m 0.0165" "--core-radius-m 0.0285" "--core-radius-m 0.052" "" "--replicate 3" "--replicate 10")
: >scaling.txt
for t in $THREADS; do
  for c in "${CASES[@]}"; do
    # shellcheck disable=SC2086
    OMP_NUM_THREADS=$t "$EXE" --dump start.dump --contacts pair_history.txt --wall-contacts wall_history.txt \
      --steps "$STEPS" $c ${DEMCAL_ARGS:-} >case.json
    python3 - "$t" "$c" <<'EOF' | tee -a scaling.txt
import json, sys
d = json.load(open("case.json"))
print(d["particles"], sys.argv[1], d["ms_per_step"], d["ns_per_particle_step"], d["list_pairs"], repr(sys.argv[2] or "whole bed"))
EOF
  done
done
echo "== uptime after: $(uptime)"
python3 - <<'EOF'
rows = [l.split(maxsplit=5) for l in open("scaling.txt")]
ref = {t: float(ns) for n, t, ms, ns, pairs, c in rows if int(n) == 29776}
print(f"{'particles':>10} {'threads':>7} {'ms/step':>9} {'ns/particle-step':>17} {'vs 29,776':>9}  bed")
worst = 0.0
for n, t, ms, ns, pairs, c in rows:
    r = float(ns) / ref[t]
    worst = max(worst, abs(r - 1))
    print(f"{int(n):>10} {t:>7} {float(ms):>9.3f} {float(ns):>17.1f} {r:>9.2f}  {c.strip().strip(chr(39))}")
print(f"largest deviation of the time per particle-step from the 29,776-sphere bed: {100 * worst:.0f} %")
EOF
