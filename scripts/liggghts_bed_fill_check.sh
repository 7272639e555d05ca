#!/usr/bin/env bash
# Issue 17, point 3: the exported 400 g spouted-bed fill settles in LIGGGHTS
# to a static bed height within 0.3 cm of demcal's fill
# (experiments_data/spouted_bed/fill_results.json, docs/validation.md).
# Too long for the test suite (29,399 spheres, about 35,000 steps): run by hand.
#
#   scripts/liggghts_bed_fill_check.sh [BUILD_DIR] [OUT_DIR]
#     BUILD_DIR  default build (needs demcal and measure_liggghts_bed)
#     OUT_DIR    default BUILD_DIR/liggghts_bed_fill_<LOAD>g
# Env: NP (MPI processes, default 2), LOAD (400, 300 or 200; default 400),
#      PARAMS (default experiments_data/parameter_sets/measured.toml, the set
#      fill_results.json was made with), TIMEOUT_S (default 0 = none: stop
#      LIGGGHTS after this many seconds and measure the bed of its last rest
#      check, reported as not settled).
# Last line: liggghts_bed_height_m=X demcal_bed_height_m=Y difference_m=Z within_0p3_cm=yes|no
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
BUILD="$(cd "${1:-$ROOT/build}" && pwd)"
LOAD="${LOAD:-400}"
OUT="${2:-$BUILD/liggghts_bed_fill_${LOAD}g}"
NP="${NP:-2}"
PARAMS="${PARAMS:-$ROOT/experiments_data/parameter_sets/measured.toml}"
command -v liggghts >/dev/null || { echo "liggghts_bed_fill_check.sh: liggghts not found (scripts/install_deps.sh)" >&2; exit 2; }
for exe in demcal measure_liggghts_bed; do
  [ -x "$BUILD/$exe" ] || { echo "liggghts_bed_fill_check.sh: $BUILD/$exe not built" >&2; exit 2; }
done
rm -rf "$OUT"
"$BUILD/demcal" export liggghts --params "$PARAMS" --case spouted_bed_fill --load-g "$LOAD" --out "$OUT"
cd "$OUT"
start=$(date +%s)
rc=0
timeout "${TIMEOUT_S:-0}" mpirun --allow-run-as-root -np "$NP" liggghts -in in.spouted_bed_fill -echo none \
  -log log.liggghts > liggghts.out 2>&1 || rc=$?
wall=$(( $(date +%s) - start ))
if [ $rc -eq 124 ]; then
  echo "LIGGGHTS stopped after TIMEOUT_S=$TIMEOUT_S s, not settled; last rest check: $(tail -1 bed_log.txt)"
elif [ $rc -ne 0 ]; then
  tail -20 liggghts.out >&2; exit 1
fi
grep "settled at" liggghts.out || echo "rest criterion not met (see bed_log.txt)"
[ -f bed_final.dump ] || { echo "no bed_final.dump" >&2; exit 1; }
"$BUILD/measure_liggghts_bed" bed_final.dump "$PARAMS" > bed_liggghts.json
/usr/bin/python3 - "$ROOT/experiments_data/spouted_bed/fill_results.json" bed_liggghts.json "$LOAD" "$wall" "$NP" <<'PYEOF'
import json, sys
ref = json.load(open(sys.argv[1]))["loads"][sys.argv[3] + "g"]
lig = json.load(open(sys.argv[2]))
h_l, h_d = lig["bed_height_m"], ref["bed_height_m"]
diff = h_l - h_d
print(f"n_particles {lig['n_particles']} (demcal {ref['n_particles']}); bed voidage LIGGGHTS {lig['bed_voidage']:.4f}, "
      f"demcal {ref['bed_voidage']:.4f}; axis top LIGGGHTS {lig['bed_height_axis_top_m']:.5f} m, demcal "
      f"{ref['bed_height_axis_top_m']:.5f} m; LIGGGHTS wall time {sys.argv[4]} s on {sys.argv[5]} processes")
print(f"liggghts_bed_height_m={h_l:.5f} demcal_bed_height_m={h_d:.5f} difference_m={diff:+.5f} "
      f"within_0p3_cm={'yes' if abs(diff) <= 0.003 else 'no'}")
PYEOF
