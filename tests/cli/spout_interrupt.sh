#!/usr/bin/env bash
# demcal spout survives interrupts (issue 15): a tiny coarse-grained run
# (the one of spout_contract.sh) is
#   1. sent SIGTERM once its first checkpoint exists: it finishes the fluid
#      step, writes a checkpoint and series.partial.csv, says how to resume
#      and exits 143 (128 + SIGTERM); no result.json;
#   2. sent SIGKILL once its first checkpoint exists: nothing runs on exit;
#      the last committed checkpoint set is whole (generation files named by
#      the state file);
# and both, resumed with --resume, give the uninterrupted run's curve.csv;
#   3. run with a divergence bound of 0.05 m/s (the fluidized parcels pass
#      it within the first fluid steps): exit 4, diverged.json naming the
#      particle and the step, no result.json.
# Tolerance: none (byte-identical rows). The checkpoint holds the whole
# state (DEM particles, contact history, neighbour list, gas fields, the
# curve's accumulators) in full double precision and the run uses one
# thread, so a resumed run repeats the same floating-point operations in the
# same order; spout_contract.sh asserts the same for --stop-at. Any
# difference is a restart bug, not noise.
set -u
DEMCAL="$1"; ROOT="$2"
TMP=$(mktemp -d); trap 'rm -rf "$TMP"' EXIT
export OMP_NUM_THREADS=1 OMP_WAIT_POLICY=passive
fail=0
ok() { echo "ok   $*"; }
bad() { echo "FAIL $*"; fail=1; }
TINY=(--params "$ROOT/experiments_data/parameter_sets/measured.toml" --load-g 400 --particles 400 --coarse-grain 1.5
      --cell-size-m 0.00879 --coupling-interval 8 --u-low 8 --u-high 9 --rate 40 --start-time 0.01 --hold 0.01
      --bin-width 0.5 --checkpoint-every 0.02 --no-plots --no-fields)
"$DEMCAL" spout "${TINY[@]}" --out "$TMP/a" > /dev/null 2> "$TMP/a.log" || { bad "uninterrupted run"; tail -5 "$TMP/a.log"; exit 1; }
BED=(--bed "$TMP/a/bed_checkpoint.h5")

wait_for_checkpoint() {  # dir pid: until the first state file is committed
  for _ in $(seq 1 3000); do
    [ -s "$1/spout_checkpoint.state.json" ] && return 0
    kill -0 "$2" 2>/dev/null || return 1
    sleep 0.1
  done
  return 1
}

# ---- 1. SIGTERM
"$DEMCAL" spout "${TINY[@]}" "${BED[@]}" --out "$TMP/t" > /dev/null 2> "$TMP/t1.log" &
pid=$!
wait_for_checkpoint "$TMP/t" $pid || bad "no checkpoint before the run ended"
kill -TERM $pid; wait $pid; rc=$?
[ $rc -eq 143 ] && ok "SIGTERM: exit 143" || { bad "SIGTERM: exit $rc"; tail -3 "$TMP/t1.log"; }
grep -q "interrupted by signal 15" "$TMP/t1.log" && grep -q -- "--resume" "$TMP/t1.log" \
  && ok "SIGTERM: says how to resume: $(grep 'interrupted by signal' "$TMP/t1.log" | head -1)" || bad "SIGTERM message"
[ -s "$TMP/t/series.partial.csv" ] && [ ! -e "$TMP/t/result.json" ] && ok "SIGTERM: series.partial.csv, no result.json" \
  || bad "SIGTERM files: $(ls "$TMP/t")"
"$DEMCAL" spout "${TINY[@]}" "${BED[@]}" --out "$TMP/t" --resume > /dev/null 2> "$TMP/t2.log"; rc=$?
grep -q "resumed from" "$TMP/t2.log" || bad "SIGTERM: no resume line"
if [ $rc -eq 0 ] && cmp -s <(grep -v '^#' "$TMP/a/curve.csv") <(grep -v '^#' "$TMP/t/curve.csv"); then
  ok "SIGTERM + resume: curve identical to the uninterrupted run"
else
  bad "SIGTERM + resume: curve differs (rc $rc)"; diff "$TMP/a/curve.csv" "$TMP/t/curve.csv" | head -5
fi

# ---- 2. SIGKILL
"$DEMCAL" spout "${TINY[@]}" "${BED[@]}" --out "$TMP/k" > /dev/null 2> "$TMP/k1.log" &
pid=$!
wait_for_checkpoint "$TMP/k" $pid || bad "no checkpoint before the run ended (SIGKILL case)"
sleep 0.3
kill -KILL $pid; wait $pid; rc=$?
[ $rc -eq 137 ] && ok "SIGKILL: killed (137)" || bad "SIGKILL: exit $rc (the run ended before the kill?)"
gen=$(/usr/bin/python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['checkpoint_files'])" "$TMP/k/spout_checkpoint.state.json")
[ -s "$TMP/k/$gen.dem.h5" ] && [ -s "$TMP/k/$gen.gas.h5" ] && ok "SIGKILL: committed checkpoint set $gen is whole" \
  || bad "SIGKILL: checkpoint set $gen incomplete: $(ls "$TMP/k")"
# a damaged state file (a solid-fraction plane cut short, as a torn or
# hand-edited file could be): the resume refuses it with exit 2 and names
# the file and the field, before anything is read out of range
cp -r "$TMP/k" "$TMP/damaged"
/usr/bin/python3 - "$TMP/damaged/spout_checkpoint.state.json" << 'PY'
import json, sys
j = json.load(open(sys.argv[1]))
j["bins"] = j["bins"] or [{"branch": 1, "index": 0, "u_sum": 1, "dp_sum": 1, "dp_sq": 1, "n": 1, "phi_n": 1, "phi_sum": []}]
j["bins"][0]["phi_n"] = max(1, j["bins"][0]["phi_n"]); j["bins"][0]["phi_sum"] = [0.5, 0.5]
json.dump(j, open(sys.argv[1], "w"))
PY
"$DEMCAL" spout "${TINY[@]}" --out "$TMP/damaged" --resume > /dev/null 2> "$TMP/damaged.log"; rc=$?
[ $rc -eq 2 ] && grep -q "spout_checkpoint.state.json.*phi_sum" "$TMP/damaged.log" \
  && ok "damaged state file: exit 2: $(grep -m1 phi_sum "$TMP/damaged.log")" \
  || { bad "damaged state file: exit $rc"; tail -3 "$TMP/damaged.log"; }
# resumed WITHOUT --bed: the folder has a run checkpoint but no
# bed_checkpoint.h5; the run checkpoint holds every particle, so it must
# resume, not fill a new bed
"$DEMCAL" spout "${TINY[@]}" --out "$TMP/k" --resume > /dev/null 2> "$TMP/k2.log"; rc=$?
grep -q "resumed from" "$TMP/k2.log" || bad "SIGKILL: no resume line"
grep -q "filling the bed" "$TMP/k2.log" && bad "SIGKILL: resume without --bed filled a new bed" \
  || ok "SIGKILL: resume without --bed used the run checkpoint (no refill)"
if [ $rc -eq 0 ] && cmp -s <(grep -v '^#' "$TMP/a/curve.csv") <(grep -v '^#' "$TMP/k/curve.csv"); then
  ok "SIGKILL + resume: curve identical to the uninterrupted run"
else
  bad "SIGKILL + resume: curve differs (rc $rc)"; diff "$TMP/a/curve.csv" "$TMP/k/curve.csv" | head -5
fi
# ---- 3. divergence guard forced
"$DEMCAL" spout "${TINY[@]}" "${BED[@]}" --out "$TMP/d" --max-particle-speed-m-s 0.05 > /dev/null 2> "$TMP/d.log"; rc=$?
[ $rc -eq 4 ] && ok "speed bound 0.05 m/s: exit 4: $(grep -o 'diverged: particle [0-9]* (id [0-9]*) at step [0-9]*' "$TMP/d.log")" \
  || { bad "speed bound: exit $rc"; tail -3 "$TMP/d.log"; }
/usr/bin/python3 - "$TMP/d/diverged.json" <<'PY' && ok "diverged.json: reason names the particle, step and cause" || bad "diverged.json"
import json, sys
j = json.load(open(sys.argv[1]))
assert j["diverged"] is True and "particle" in j["reason"] and "at step" in j["reason"] and "Likely cause" in j["reason"], j
assert "exceeds the bound 0.05 m/s" in j["reason"], j["reason"]
PY
[ ! -e "$TMP/d/result.json" ] || bad "a diverged run wrote result.json"
ls -a "$TMP/k" | grep -q '\.tmp\.' && echo "note: a temporary file of the killed run remains (harmless; never read)"
exit $fail
