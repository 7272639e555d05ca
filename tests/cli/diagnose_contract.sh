#!/usr/bin/env bash
# demcal diagnose: JSON contract of design.md section 6 on a small synthetic
# free-fall dataset with hidden air drag (24 drops, 2 % noise; about 40 s on
# 2 cores: 480 DEM runs for the surrogate, 32 for the DEM check of the named
# cause and 48 for dem_check), the PNG
# (or the note when matplotlib is missing), and exit code 2 on bad input.
set -u
DEMCAL="$1"; ROOT="$2"
PY=/usr/bin/python3
TMP=$(mktemp -d); trap 'rm -rf "$TMP"' EXIT
SETS="$ROOT/experiments_data/parameter_sets"
fail=0
"$DEMCAL" synth --test free_fall --params "$SETS/measured.toml" --out "$TMP/ff.csv" --seed 5 --trials 24 --pair pw \
  --noise-rel 0.02 --hidden-effect air_drag > /dev/null 2>&1 || { echo "FAIL synth air_drag"; fail=1; }
grep -q "hidden_effect air_drag (air_drag_multiplier = 1)" "$TMP/ff.csv" || { echo "FAIL synth header lacks the effect"; fail=1; }
"$DEMCAL" diagnose --test free_fall --data "$TMP/ff.csv" --out-dir "$TMP/out" --json > "$TMP/d.json" 2> "$TMP/d.err" \
  || { echo "FAIL diagnose exit"; cat "$TMP/d.err"; fail=1; }
$PY -c '
import json, os, sys
j = json.load(sys.stdin)
for k in ("test", "baseline", "discrepancy_detected", "cause", "extended", "gain", "candidates"): assert k in j, k
for k in ("model", "params", "rmse", "bic"): assert k in j["baseline"], k
assert j["test"] == "free_fall"
assert j["discrepancy_detected"] is True, j["baseline"]["residual_structure"]
assert j["cause"] == "air_drag", (j["cause"], j["candidates"])
for k in ("rmse_ratio", "delta_bic", "heldout_rmse_ratio"): assert k in j["gain"], k
assert j["gain"]["delta_bic"] < -10 and j["gain"]["heldout_rmse_ratio"] < 1
assert {c["mechanism"] for c in j["candidates"]} >= {"air_drag", "velocity_dependent_restitution"}
assert abs(j["extended"]["params"]["pw"]["restitution"] - 0.75) < 0.01, j["extended"]["params"]
assert j["dem_check"]["extended_rmse"] < j["dem_check"]["baseline_rmse"]
v = j["dem_verification"]  # the full-DEM check of the named cause (16 held-out rows, 2 runs each)
assert v["mechanism"] == "air_drag" and v["confirmed"] is True, v
assert v["dem_runs"] == 32 and len(v["rows"]) == 16, v
assert v["dem_heldout_gain"] >= 0.5 * v["surrogate_heldout_gain"] > 0, v
assert os.path.exists(j["residuals_csv"])
assert j["plot_png"] is None and "plot_note" in j or os.path.getsize(j["plot_png"]) > 1000
' < "$TMP/d.json" || { echo "FAIL diagnose json"; cat "$TMP/d.json" | head -60; cat "$TMP/d.err"; fail=1; }
cat "$TMP/d.err"
# Bad option: a negative number of DEM-check rows -> exit 2 naming the option.
"$DEMCAL" diagnose --test free_fall --data "$TMP/ff.csv" --dem-verify-rows -1 > /dev/null 2> "$TMP/v.err"; rc=$?
[ $rc -eq 2 ] && grep -q "dem-verify-rows" "$TMP/v.err" || { echo "FAIL --dem-verify-rows -1 rc=$rc"; cat "$TMP/v.err"; fail=1; }
# Bad input: no measured column -> exit 2 with the file named.
printf 'pair,drop_height_m\npw,0.5\n' > "$TMP/nomeas.csv"
"$DEMCAL" diagnose --test free_fall --data "$TMP/nomeas.csv" > /dev/null 2> "$TMP/e.err"; rc=$?
[ $rc -eq 2 ] && grep -q "nomeas.csv" "$TMP/e.err" || { echo "FAIL bad input rc=$rc"; cat "$TMP/e.err"; fail=1; }
"$DEMCAL" synth --test launch_ramp --params "$SETS/measured.toml" --out "$TMP/x.csv" --hidden-effect tilt_rate_lag > /dev/null 2> "$TMP/s.err"; rc=$?
[ $rc -eq 2 ] && grep -q "ramp_transition_loss" "$TMP/s.err" || { echo "FAIL synth bad effect rc=$rc"; cat "$TMP/s.err"; fail=1; }
# The launch ramp's ends design: every release at 5 mm or at the top of the
# 0.1 m ramp (0.9 x 0.1 m x sin angle), recorded in the header; a bad value
# and a ramp design on another test exit 2 naming the option.
"$DEMCAL" synth --test launch_ramp --params "$SETS/measured.toml" --out "$TMP/ends.csv" --trials 6 --pair pw \
  --ramp-heights ends > /dev/null 2>&1 || { echo "FAIL synth --ramp-heights ends"; fail=1; }
grep -q -- "--ramp-heights ends" "$TMP/ends.csv" || { echo "FAIL ends design not in the header"; fail=1; }
$PY - "$TMP/ends.csv" <<'EOF' || { echo "FAIL ends design heights"; fail=1; }
import csv, math, sys
rows = list(csv.DictReader(l for l in open(sys.argv[1]) if not l.startswith("#")))
assert len(rows) == 6, len(rows)
for r in rows:
    h, a = float(r["release_height_m"]), float(r["ramp_angle_deg"])
    top = min(0.06, 0.9 * 0.1 * math.sin(math.radians(a)))
    assert abs(h - 0.005) < 1e-9 or abs(h - top) < 1e-6, (h, a, top)
EOF
"$DEMCAL" synth --test launch_ramp --params "$SETS/measured.toml" --out "$TMP/y.csv" --ramp-heights middle > /dev/null 2> "$TMP/r.err"; rc=$?
[ $rc -eq 2 ] && grep -q "ramp-heights" "$TMP/r.err" || { echo "FAIL --ramp-heights middle rc=$rc"; cat "$TMP/r.err"; fail=1; }
"$DEMCAL" synth --test free_fall --params "$SETS/measured.toml" --out "$TMP/y.csv" --ramp-heights ends > /dev/null 2> "$TMP/r.err"; rc=$?
[ $rc -eq 2 ] && grep -q "ramp_heights" "$TMP/r.err" || { echo "FAIL --ramp-heights on free_fall rc=$rc"; cat "$TMP/r.err"; fail=1; }
exit $fail
