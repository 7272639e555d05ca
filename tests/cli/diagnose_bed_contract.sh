#!/usr/bin/env bash
# demcal diagnose-bed: --help exits 0; a bad manifest exits 2 with one line
# naming file, line, key and rule; the shipped manifest runs and its JSON on
# stdout equals --out, with a deviation row per study and criterion and a
# conclusion per scale; --markdown writes the tables.
set -u
DEMCAL="$1"; ROOT="$2"
TMP=$(mktemp -d); trap 'rm -rf "$TMP"' EXIT
fail=0
"$DEMCAL" diagnose-bed --help >/dev/null 2>&1 || { echo "FAIL help"; fail=1; }
bad() {  # name expected-text manifest-text
  local name=$1 want=$2
  printf '%b' "$3" > "$TMP/m.toml"
  "$DEMCAL" diagnose-bed --manifest "$TMP/m.toml" >/dev/null 2>"$TMP/err"; local rc=$?
  local msg; msg=$(cat "$TMP/err")
  if [ $rc -ne 2 ]; then echo "FAIL $name: exit $rc (want 2): $msg"; fail=1; return; fi
  case "$msg" in *"$want"*) echo "ok   $name: $msg";; *) echo "FAIL $name: '$want' not in: $msg"; fail=1;; esac
  [ "$(wc -l < "$TMP/err")" -le 1 ] || { echo "FAIL $name: more than one line"; fail=1; }
}
bad syntax "TOML syntax error" '[[study]\n'
bad no_study "key 'study'" 'primary_criterion = "fountain"\n'
bad candidate "m.toml:1: key 'study.candidate'" '[[study]]\ncandidate = "magic"\nscale = "full"\nload_g = 400\ndir = "x"\n'
bad no_result "has no result.json" '[[study]]\ncandidate = "baseline"\nscale = "full"\nload_g = 400\ndir = "nowhere"\n'
rm -f "$TMP/m.toml"
"$DEMCAL" diagnose-bed --manifest "$TMP/none.toml" >/dev/null 2>"$TMP/err"; rc=$?
grep -q "cannot be read" "$TMP/err" && [ $rc -eq 2 ] || { echo "FAIL missing file: exit $rc: $(cat "$TMP/err")"; fail=1; }
"$DEMCAL" diagnose-bed --manifest "$ROOT/experiments_data/spouted_bed/bed_diagnosis.toml" --json \
  --out "$TMP/d.json" --markdown "$TMP/d.md" > "$TMP/out.json" 2>"$TMP/err"
rc=$?
if [ $rc -ne 0 ]; then echo "FAIL run: exit $rc: $(cat "$TMP/err")"; fail=1; else
  /usr/bin/python3 - "$TMP/out.json" "$TMP/d.json" "$TMP/d.md" <<'PY' || fail=1
import json, sys
a = json.load(open(sys.argv[1])); b = json.load(open(sys.argv[2]))
assert a == b, "stdout and --out differ"
assert a["reference_loads_g"] == [400, 300, 200]
assert len(a["deviations"]) == 3 * len(a["studies"]), "one deviation row per study and criterion"
for d in a["deviations"]:
    if d["u_ms_m_s"] is not None:
        lo, hi = d["deviation_ci95_m_s"]
        assert lo <= d["deviation_m_s"] <= hi
        assert d["measured_inside"] == (lo <= 0 <= hi)
assert {c["scale"] for c in a["conclusions"]} == {s["scale"] for s in a["studies"]}
md = open(sys.argv[3]).read()
assert "| candidate | scale | load (g) |" in md
print("ok   run: %d studies, conclusions: %s" % (len(a["studies"]), [c["summary"] for c in a["conclusions"]]))
PY
fi
exit $fail
