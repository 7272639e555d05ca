#!/usr/bin/env bash
# Correctness check (no timings) of the contact history that
# bench/compare_liggghts.sh carries from LIGGGHTS into demcal's start state,
# on a small random bed that settles in minutes: 3,000 spheres of
# ../shared/bench/liggghts/pour_random.in poured into a cylinder of radius
# CYL (default 0.03 m, about 9 layers) instead of 0.09 m, same law, step and
# walls. Runs STEPS steps (default 1000) in LIGGGHTS (1 process) and in
# demcal's bench_settled_bed (1 thread) with and without the imported
# springs, and prints the kinetic energies, bed tops and per-sphere position
# differences of the three final states.
#
#   bench/check_liggghts_history.sh             # BUILD_DIR=build STEPS=1000 CYL=0.03
# Needs liggghts (Debian package) and a built bench_settled_bed.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
source "$ROOT/bench/liggghts_start_state.sh"
REF=${LIGGGHTS_REF:-$ROOT/../shared/bench/liggghts}
BENCH_EXE=${BUILD_DIR:-$ROOT/build}/bench_settled_bed
STEPS=${STEPS:-1000}
CYL=${CYL:-0.03}
WORK=$ROOT/bench/work/history_check_$CYL
mkdir -p "$WORK"
cd "$WORK"
DUMP_COLS="id x y z radius vx vy vz omegax omegay omegaz"
DUMP_FMT='modify format "%d %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g"'
# (a) the small bed: 3,000 spheres inserted in a cylinder of radius CYL - 3 mm,
#     12 cm high, settled for 80,000 steps (KE about 1e-14 J at CYL = 0.03).
if [[ ! -f narrow.restart ]]; then
  sed -e "s/zcylinder 0.09 0. 0./zcylinder $CYL 0. 0./" \
      -e "s/^region ins cylinder z 0 0 0.085 0.002 0.39 units box/region ins cylinder z 0 0 $(python3 -c "print($CYL - 0.003)") 0.002 0.12 units box/" \
      -e 's/particles_in_region 29776/particles_in_region 3000/' -e 's/^run 150000/run 80000/' \
      -e 's/random.restart/narrow.restart/' "$REF/pour_random.in" >pour_narrow.in
  liggghts -in pour_narrow.in -log none -echo none >pour_narrow.out
fi
# (b) the start state and its springs, exported as compare_liggghts.sh does.
grep -v '^run ' "$REF/bench.in" | sed -e "s/^read_restart .*/read_restart narrow.restart/" \
  -e "s/zcylinder 0.09 0. 0./zcylinder $CYL 0. 0./" >model.in
liggghts_export_start_state
# (c) STEPS steps in both codes.
cp model.in run_np1.in
{ echo "run $STEPS"; echo "write_dump all custom liggghts_final.dump $DUMP_COLS $DUMP_FMT"; } >>run_np1.in
OMP_NUM_THREADS=1 liggghts -in run_np1.in -log none -echo none >liggghts.out
OMP_NUM_THREADS=1 "$BENCH_EXE" --dump start.dump --contacts pair_history.txt --wall-contacts wall_history.txt \
  --steps "$STEPS" --cylinder-radius-m "$CYL" --out demcal_history.dump >demcal_history.json
OMP_NUM_THREADS=1 "$BENCH_EXE" --dump start.dump --steps "$STEPS" --cylinder-radius-m "$CYL" \
  --out demcal_no_history.dump >demcal_no_history.json
# (d) the physics of the three final states (compare_liggghts_analyse.py's definitions).
python3 - "$ROOT/bench" "$STEPS" <<'PY'
import json, sys
sys.path.insert(0, sys.argv[1])
from compare_liggghts_analyse import read_dump, physics, displacement
s, L = read_dump("start.dump"), read_dump("liggghts_final.dump")
H, N = read_dump("demcal_history.dump"), read_dump("demcal_no_history.dump")
dj = json.load(open("demcal_history.json"))
print(f"{len(s)} spheres, {sys.argv[2]} steps; springs carried: {dj['history_pairs_matched']} of "
      f"{dj['history_pairs_read']} pairs, {dj['history_walls_matched']} of {dj['history_walls_read']} walls")
for name, a in (("start", s), ("liggghts", L), ("demcal history", H), ("demcal no history", N)):
    p = physics(a)
    print(f"{name:>17} | KE trans {p['ke_translational_j']:.4e} J, rot {p['ke_rotational_j']:.4e} J | "
          f"top p99 {p['bed_top_p99_m']:.8f} m, max {p['bed_top_max_m']:.8f} m, mean z {p['mean_z_m']:.10f} m")
pl = physics(L)
for name, a in (("demcal history", H), ("demcal no history", N)):
    p = physics(a)
    rms, mx = displacement(L, a)
    print(f"{name:>17} - LIGGGHTS: KE trans x{p['ke_translational_j'] / pl['ke_translational_j']:.3f}, "
          f"top p99 {p['bed_top_p99_m'] - pl['bed_top_p99_m']:+.2e} m, "
          f"positions rms {rms:.2e} m, max {mx:.2e} m")
PY
