#!/usr/bin/env bash
# A bootstrap fit that survives kill -9 and SIGTERM (issue 15, docs/reliability.md):
# `demcal fit --bootstrap N --checkpoint FILE` writes every finished refit
# to FILE (atomically); `--resume` reuses them, advances the resampling
# stream past them and does the rest. The claim tested: the resumed run's
# interval is the uninterrupted run's EXACTLY (same operations in the same
# order on one thread; the refits taken from the file are the doubles the
# first run computed, written by nlohmann::json with round-trip precision).
# 12 free-fall rows, the default per-row surrogate path, one thread:
#  1. uninterrupted, N = 600: the reference;
#  2. a checkpoint cut to its first 150 refits (what a kill leaves: the
#     file is rewritten atomically after each refit), --resume: = reference;
#  3. kill -9 once the checkpoint holds >= 20 refits, --resume: = reference;
#  4. SIGTERM the same way: exit 143, then --resume: = reference;
#  5. wrong uses exit 2 with the field named: --resume without --checkpoint,
#     a checkpoint of another seed, a checkpoint whose fit differs (fit_x),
#     a missing checkpoint file.
set -u
DEMCAL="$1"; ROOT="$2"
PY=/usr/bin/python3
TMP=$(mktemp -d); trap 'rm -rf "$TMP"' EXIT
export OMP_NUM_THREADS=1 OMP_WAIT_POLICY=passive DEMCAL_PROGRESS=0
SRC="$ROOT/experiments_data/synthetic/free_fall.csv"
{ grep '^#' "$SRC"; grep -v '^#' "$SRC" | sed -n '1,7p;60,65p'; } > "$TMP/ff.csv"
N=600
ARGS=(fit --test free_fall --data "$TMP/ff.csv" --bootstrap $N --seed 7 --json)
fail=0
ok() { echo "ok   $*"; }
bad() { echo "FAIL $*"; fail=1; }
same() {  # $1 reference JSON, $2 resumed JSON, $3 what
  $PY - "$1" "$2" <<'PYEOF' && ok "$3: bootstrap interval = the uninterrupted run's, exactly" || bad "$3: the resumed result differs"
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:])
for k in ("params", "std", "bootstrap_ci95"):
    assert a[k] == b[k], (k, a[k], b[k])
assert b["bootstrap"]["done"] == b["bootstrap"]["requested"], b["bootstrap"]
PYEOF
}
refits() { $PY -c "import json,sys; print(len(json.load(open(sys.argv[1]))['refits']))" "$1" 2>/dev/null || echo 0; }

"$DEMCAL" "${ARGS[@]}" --checkpoint "$TMP/ref_ck.json" > "$TMP/ref.json" 2> "$TMP/ref.err"; rc=$?
[ $rc -eq 0 ] && [ "$(refits "$TMP/ref_ck.json")" = $N ] && ok "reference: $N refits, all in the checkpoint" \
  || { bad "reference: rc $rc, $(refits "$TMP/ref_ck.json") refits in the checkpoint"; tail -3 "$TMP/ref.err"; exit 1; }

# 2. a cut checkpoint
$PY - "$TMP/ref_ck.json" "$TMP/cut_ck.json" <<'PYEOF'
import json, sys
j = json.load(open(sys.argv[1])); j["refits"] = j["refits"][:150]; json.dump(j, open(sys.argv[2], "w"))
PYEOF
"$DEMCAL" "${ARGS[@]}" --checkpoint "$TMP/cut_ck.json" --resume > "$TMP/cut.json" 2> "$TMP/cut.err"; rc=$?
[ $rc -eq 0 ] && grep -q "150 of $N refits done" "$TMP/cut.err" && ok "resume from 150 refits: exit 0, says so" \
  || bad "resume from a cut checkpoint: rc $rc: $(tail -2 "$TMP/cut.err")"
same "$TMP/ref.json" "$TMP/cut.json" "cut checkpoint"

# 3, 4. kill while the bootstrap runs, then resume
kill_and_resume() {  # $1 name, $2 signal, $3 expected exit code of the killed run
  local name=$1 sig=$2 want=$3 i
  "$DEMCAL" "${ARGS[@]}" --checkpoint "$TMP/${name}_ck.json" > "$TMP/${name}_1.json" 2> "$TMP/${name}_1.err" &
  local pid=$!
  for i in $(seq 1 3000); do
    [ "$(refits "$TMP/${name}_ck.json")" -ge 20 ] && break
    sleep 0.05
  done
  kill -"$sig" $pid; wait $pid; local rc=$?
  local done_before; done_before=$(refits "$TMP/${name}_ck.json")
  [ $rc -eq $want ] && ok "$name: the run ended with exit $rc after $done_before refits" || bad "$name: exit $rc (want $want)"
  "$DEMCAL" "${ARGS[@]}" --checkpoint "$TMP/${name}_ck.json" --resume > "$TMP/${name}_2.json" 2> "$TMP/${name}_2.err"; rc=$?
  [ $rc -eq 0 ] && ok "$name: resumed, exit 0" || bad "$name: resume exit $rc: $(tail -2 "$TMP/${name}_2.err")"
  same "$TMP/ref.json" "$TMP/${name}_2.json" "$name"
}
kill_and_resume kill9 KILL 137
kill_and_resume sigterm TERM 143

# 5. wrong uses
expect2() {  # $1 what, $2 pattern in the message, then the arguments
  local what=$1 pat=$2; shift 2
  "$DEMCAL" "$@" > /dev/null 2> "$TMP/e.err"; local rc=$?
  [ $rc -eq 2 ] && grep -q -- "$pat" "$TMP/e.err" && ok "$what: exit 2: $(grep "^demcal: " "$TMP/e.err" | head -1)" \
    || bad "$what: exit $rc: $(head -2 "$TMP/e.err")"
}
expect2 "--resume without --checkpoint" "checkpoint" "${ARGS[@]}" --resume
expect2 "a missing checkpoint" "no bootstrap checkpoint" "${ARGS[@]}" --checkpoint "$TMP/none.json" --resume
"$DEMCAL" fit --test free_fall --data "$TMP/ff.csv" --bootstrap $N --seed 8 --json --checkpoint "$TMP/ref_ck.json" --resume \
  > /dev/null 2> "$TMP/e.err"; rc=$?
[ $rc -eq 2 ] && grep -q "seed" "$TMP/e.err" && ok "a checkpoint of another seed: exit 2: $(grep "^demcal: " "$TMP/e.err" | head -1)" \
  || bad "another seed: exit $rc: $(head -2 "$TMP/e.err")"
$PY - "$TMP/ref_ck.json" "$TMP/other_fit.json" <<'PYEOF'
import json, sys
j = json.load(open(sys.argv[1])); j["fit_x"] = [v * 1.001 for v in j["fit_x"]]; json.dump(j, open(sys.argv[2], "w"))
PYEOF
expect2 "a checkpoint of another fit" "fit_x" "${ARGS[@]}" --checkpoint "$TMP/other_fit.json" --resume
exit $fail
