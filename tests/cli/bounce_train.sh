#!/usr/bin/env bash
# Bounce-train free-fall data (design.md 6a) through the five subcommands that
# take --test free_fall: synth writes the form, virtual predicts every bounce
# after the first, fit recovers the truth (pw restitution 0.75 of
# measured.toml within 0.01 at 0.3 % noise) and reports outliers with file
# lines, compare and diagnose accept the form; a wrong header exits 2 and
# lists both accepted forms.
set -u
DEMCAL="$1"; ROOT="$2"
PY=/usr/bin/python3
TMP=$(mktemp -d); trap 'rm -rf "$TMP"' EXIT
SETS="$ROOT/experiments_data/parameter_sets"
fail=0
mkdir -p "$TMP/data"
"$DEMCAL" synth --test free_fall --params "$SETS/measured.toml" --out "$TMP/data/free_fall.csv" --seed 3 --trials 4 \
  --pair pw --noise-rel 0.003 --form bounce_train --bounces 5 > /dev/null 2> "$TMP/s.err" \
  || { echo "FAIL synth bounce_train: $(cat "$TMP/s.err")"; fail=1; }
grep -q "^pair,bounce,interval_s,trial$" "$TMP/data/free_fall.csv" || { echo "FAIL synth header"; fail=1; }
"$DEMCAL" virtual --test free_fall --params "$SETS/measured.toml" --data "$TMP/data/free_fall.csv" --json > "$TMP/v.json" 2>/dev/null \
  || { echo "FAIL virtual exit"; fail=1; }
$PY -c '
import json, sys
j = json.load(open(sys.argv[1]))
assert j["unit"] == "s" and j["form"] == "bounce_train", j
rows = j["rows"]
assert len(rows) == 16, len(rows)   # 4 trials x bounces 2..5
assert all(r["bounce"] >= 2 and r["predicted"] > 0 for r in rows)
# each later interval is shorter than the one before it (e < 1)
for a, b in zip(rows, rows[1:]):
    if a["trial"] == b["trial"]: assert b["predicted"] < a["predicted"], (a, b)
' "$TMP/v.json" || { echo "FAIL virtual JSON"; fail=1; }
"$DEMCAL" fit --test free_fall --data "$TMP/data/free_fall.csv" --loss huber --json > "$TMP/f.json" 2>/dev/null \
  || { echo "FAIL fit exit"; fail=1; }
$PY -c '
import json, sys
j = json.load(open(sys.argv[1]))
e = j["params"]["pw"]["restitution"]
assert abs(e - 0.75) < 0.01, e
assert j["loss"]["name"] == "huber" and "outliers" in j and j["unit"] == "s"
assert all("line" in r and "standardized_residual" in r for r in j["rows"])
' "$TMP/f.json" || { echo "FAIL fit JSON"; fail=1; }
"$DEMCAL" compare --sets "$SETS/measured.toml,$SETS/literature_xiao2017.toml" --data "$TMP/data" --json > "$TMP/c.json" 2>/dev/null \
  || { echo "FAIL compare exit"; fail=1; }
$PY -c '
import json, sys
j = json.load(open(sys.argv[1]))
assert j["sets"][0]["tests"]["free_fall"]["n"] == 16, j["sets"][0]["tests"]["free_fall"]["n"]
' "$TMP/c.json" || { echo "FAIL compare JSON"; fail=1; }
"$DEMCAL" diagnose --test free_fall --data "$TMP/data/free_fall.csv" --out-dir "$TMP/diag" --no-plots --no-dem-check \
  --json > "$TMP/d.json" 2> "$TMP/d.err" || { echo "FAIL diagnose exit: $(tail -3 "$TMP/d.err")"; fail=1; }
$PY -c '
import json, sys
j = json.load(open(sys.argv[1]))
for k in ("cause", "baseline", "candidates", "findings", "defaulted"): assert k in j, k
assert j["n"] == 16
' "$TMP/d.json" || { echo "FAIL diagnose JSON"; fail=1; }
printf 'pair,bounce,interval_ms,trial\npw,1,700,1\npw,2,600,1\n' > "$TMP/bad.csv"
"$DEMCAL" fit --test free_fall --data "$TMP/bad.csv" > /dev/null 2> "$TMP/err"; rc=$?
if [ $rc -ne 2 ] || ! grep -q "bad.csv:1: column 'interval_ms'" "$TMP/err" || ! grep -q "pair,drop_height_m,rebound_height_m" "$TMP/err" \
   || ! grep -q "pair,bounce,interval_s,trial" "$TMP/err"; then
  echo "FAIL wrong header: exit $rc: $(cat "$TMP/err")"; fail=1
else
  echo "ok   wrong header: $(cat "$TMP/err")"
fi
[ $fail -eq 0 ] && echo "ok   bounce train through synth, virtual, fit, compare, diagnose"
exit $fail
