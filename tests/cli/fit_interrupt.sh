#!/usr/bin/env bash
# demcal fit and SIGINT / SIGTERM (issue 15, docs/reliability.md). A 12-row
# free-fall dataset (rows of experiments_data/synthetic/free_fall.csv) is
# fitted by the direct DEM path (every residual a DEM run), one thread:
#  1. uninterrupted, no bootstrap: the reference fit;
#  2. with --bootstrap 5000, SIGINT once the bootstrap's progress line has
#     appeared (DEMCAL_PROGRESS=1): exit 130; the fit itself is complete, so
#     its coefficients and standard errors are the reference's exactly (the
#     main fit is deterministic and does not depend on the bootstrap); the
#     fitted set is written; "bootstrap" reports done < requested and the
#     signal; with 2 or more refits done the bootstrap interval is there and
#     contains the fitted value;
#  3. SIGTERM while the main fit runs (its progress line has appeared):
#     exit 143, NO fitted set written (a half-fitted set must not pass for a
#     fit), JSON "complete": false with the signal.
# Tolerance: none (same operations in the same order on one thread).
set -u
DEMCAL="$1"; ROOT="$2"
PY=/usr/bin/python3
TMP=$(mktemp -d); trap 'rm -rf "$TMP"' EXIT
export OMP_NUM_THREADS=1 OMP_WAIT_POLICY=passive
SRC="$ROOT/experiments_data/synthetic/free_fall.csv"
{ grep '^#' "$SRC"; grep -v '^#' "$SRC" | sed -n '1,7p;60,65p'; } > "$TMP/ff.csv"
ARGS=(fit --test free_fall --data "$TMP/ff.csv" --surrogate direct --json)
fail=0
ok() { echo "ok   $*"; }
bad() { echo "FAIL $*"; fail=1; }

"$DEMCAL" "${ARGS[@]}" --out "$TMP/ref.toml" > "$TMP/ref.json" 2> "$TMP/ref.err"; rc=$?
[ $rc -eq 0 ] && [ -s "$TMP/ref.toml" ] && ok "reference fit (12 rows, direct)" \
  || { bad "reference fit: rc $rc"; tail -5 "$TMP/ref.err"; exit 1; }

# start a fit, wait for a progress line matching $3, then signal it ($2)
interrupt() {  # $1 name, $2 signal, $3 pattern, then extra arguments
  local name=$1 sig=$2 pat=$3 i
  shift 3
  DEMCAL_PROGRESS=1 "$DEMCAL" "${ARGS[@]}" --out "$TMP/$name.toml" "$@" > "$TMP/$name.json" 2> "$TMP/$name.err" &
  local pid=$!
  for i in $(seq 1 1200); do
    grep -q "$pat" "$TMP/$name.err" 2> /dev/null && break
    sleep 0.1
  done
  kill -"$sig" $pid
  wait $pid
}

interrupt boot INT "bootstrap: " --bootstrap 5000; rc=$?
[ $rc -eq 130 ] && ok "SIGINT in the bootstrap: exit 130: $(grep -o 'bootstrap interrupted by signal 2 after [0-9]* of 5000 refits' "$TMP/boot.err")" \
  || { bad "SIGINT in the bootstrap: rc $rc"; tail -3 "$TMP/boot.err" | tr '\r' '\n' | tail -3; }
[ -s "$TMP/boot.toml" ] && ok "the fitted set is written" || bad "no fitted set after an interrupted bootstrap"
$PY - "$TMP/ref.json" "$TMP/boot.json" <<'EOF' && ok "coefficients and standard errors = the reference's; bootstrap partial and marked" || bad "interrupted-bootstrap result"
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:])
assert a["params"] == b["params"], (a["params"], b["params"])
assert a["std"] == b["std"], (a["std"], b["std"])
bs = b["bootstrap"]
assert bs["requested"] == 5000 and 0 <= bs["done"] < 5000 and bs["interrupted_by_signal"] == 2, bs
assert a["bootstrap"]["interrupted_by_signal"] is None and a["bootstrap"]["requested"] == 0, a["bootstrap"]
# The partial interval is the percentile interval of the refits done: with
# few of them it need not hold the estimate (2 refits: the estimate lies
# outside their range with probability about one half: both refits on one
# side of it), so only a well-formed
# interval is required there, and the estimate inside it from 40 refits on
# (where the 2.5-97.5 % range of the refits misses the estimate only for a
# strongly skewed bootstrap distribution). Seen on the idle machine: 2
# refits, restitution 0.73842 below [0.73989, 0.74103].
import math
if bs["done"] >= 2:
    for pair, coeffs in b["params"].items():
        for name, value in coeffs.items():
            lo, hi = (float(v) for v in b["bootstrap_ci95"][pair][name])
            assert math.isfinite(lo) and math.isfinite(hi) and lo <= hi, (pair, name, lo, hi)
            if bs["done"] >= 40:
                assert lo <= value <= hi, (pair, name, lo, value, hi)
else:
    assert b["bootstrap_ci95"] == {}, b["bootstrap_ci95"]
print("  bootstrap refits done before the signal:", bs["done"])
EOF

interrupt main TERM "fit free_fall: "; rc=$?
[ $rc -eq 143 ] && ok "SIGTERM in the fit: exit 143" || { bad "SIGTERM in the fit: rc $rc"; tail -3 "$TMP/main.err"; }
[ ! -e "$TMP/main.toml" ] && ok "no fitted set written by an interrupted fit" || bad "an interrupted fit wrote a fitted set"
$PY -c "import json,sys; j=json.load(open(sys.argv[1])); assert j['complete'] is False and j['interrupted_by_signal'] == 15, j" \
  "$TMP/main.json" && ok "JSON: complete false, signal 15" || bad "interrupted-fit JSON"
grep -q "nothing written" "$TMP/main.err" && ok "the message says nothing was written" || bad "no message"
exit $fail
