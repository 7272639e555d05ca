#!/usr/bin/env bash
# demcal sensitivity with the analytic test model (seconds): bad input exits 2;
# a 2-rank mpirun gives the same results as a serial run; a study stopped
# part-way (--stop-after under mpirun, kill -9 and SIGTERM of a serial run) resumes, computes
# only the missing points (log, per-rank counts, unchanged inode and mtime of
# the finished point files) and ends with results equal to the uninterrupted
# run's. MPI is a declared dependency: the test fails (with a message) when
# mpirun is absent or demcal was built without MPI.
set -u
DEMCAL="$1"; ROOT="$2"
PY=/usr/bin/python3
TMP=$(mktemp -d); trap 'rm -rf "$TMP"' EXIT
export OMP_NUM_THREADS=1
SETS="$ROOT/experiments_data/parameter_sets"
BASE=(sensitivity --model analytic --params "$SETS/measured.toml" --method both --trajectories 6 --levels 4 --seed 11)
ARGS=("${BASE[@]}" --drag-laws gidaspow,wen_yu)
fail=0
ok() { echo "ok   $*"; }
bad() { echo "FAIL $*"; fail=1; }
npoints() { ls "$1/points" 2>/dev/null | grep -c '\.json$'; }
# "<file> <inode> <mtime ns>" of the finished point files
snapshot() { (cd "$1/points" && for f in *.json; do echo "$f $(stat -c '%i %.Y' "$f" 2>/dev/null || stat -c '%i %Y' "$f")"; done); }

# ---- bad input: exit 2 with a reason naming the option ----
"$DEMCAL" "${ARGS[@]}" --levels 3 --out "$TMP/bad" 2> "$TMP/bad.err"; rc=$?
[ $rc -eq 2 ] && grep -q -- "--levels" "$TMP/bad.err" && ok "odd --levels exits 2" || { bad "odd --levels: rc $rc"; cat "$TMP/bad.err"; }
"$DEMCAL" "${BASE[@]}" --drag-laws gidaspow,nonsense --out "$TMP/bad" 2> "$TMP/bad.err"; rc=$?
[ $rc -eq 2 ] && grep -q "unknown drag law" "$TMP/bad.err" && ok "unknown drag law exits 2" || { bad "unknown drag law: rc $rc"; cat "$TMP/bad.err"; }
"$DEMCAL" "${ARGS[@]}" --range pp.restitution=0.7:1.2 --out "$TMP/bad" 2> "$TMP/bad.err"; rc=$?
[ $rc -eq 2 ] && ok "restitution range above 1 exits 2" || { bad "range: rc $rc"; cat "$TMP/bad.err"; }

# ---- serial reference ----
t0=$(date +%s.%N)
"$DEMCAL" "${ARGS[@]}" --out "$TMP/serial" --json > "$TMP/serial.json" 2> "$TMP/serial.err" || { bad "serial run"; cat "$TMP/serial.err"; }
t1=$(date +%s.%N)
M=$($PY -c 'import json,sys; print(json.load(sys.stdin)["n_points"])' < "$TMP/serial.json" 2>/dev/null || echo 0)
[ "$M" -gt 50 ] && [ "$(npoints "$TMP/serial")" -eq "$M" ] && ok "serial: $M points in $(echo "$t1 - $t0" | bc) s" || bad "serial point files: $(npoints "$TMP/serial") of $M"
$PY - "$TMP/serial.json" "$SETS/measured.toml" <<'EOF' && ok "serial: Morris mu* of 'linear' = a_i (high - low), sigma 0; drag-law difference 0.5" || bad "serial statistics"
import json, sys
j = json.load(open(sys.argv[1]))
assert j["complete"] and j["n_failed"] == 0, j["n_failed"]
for i, (f, m) in enumerate(zip(j["factors"], j["morris"]["factors"])):
    want = (i + 1) * (f["high"] - f["low"])
    assert abs(m["mu_star"]["linear"] - want) < 1e-12 * max(1, want), (f, m["mu_star"]["linear"], want)
    assert abs(m["sigma"]["linear"]) < 1e-12, m["sigma"]
    assert abs(j["oat"][i]["derivative"]["linear"] - (i + 1)) < 1e-9, j["oat"][i]
assert j["morris"]["factors"][0]["sigma"]["interaction"] > 0
assert abs(j["drag_law_effects"][0]["difference"]["linear"] - 0.5) < 1e-12
assert j["morris"]["factors"][0]["n_effects"]["partial"] < 6   # NaN region skipped
assert j["oat"][0]["y_high"]["partial"] is None
EOF
grep -q "resuming: 0 of $M points already done" "$TMP/serial.err" && ok "serial log" || bad "serial log"

# ---- kill -9 a serial run part-way, then resume ----
"$DEMCAL" "${ARGS[@]}" --analytic-delay-s 0.1 --out "$TMP/kill" 2> "$TMP/kill1.err" &
pid=$!
for _ in $(seq 1 200); do [ "$(npoints "$TMP/kill")" -ge 8 ] && break; sleep 0.05; done
kill -9 $pid 2>/dev/null; wait $pid 2>/dev/null
K=$(npoints "$TMP/kill")
[ "$K" -ge 8 ] && [ "$K" -lt "$M" ] && [ ! -e "$TMP/kill/sensitivity.json" ] && ok "killed after $K of $M points" || bad "kill: $K points"
snapshot "$TMP/kill" > "$TMP/kill.before"
sleep 1.1
"$DEMCAL" "${ARGS[@]}" --out "$TMP/kill" 2> "$TMP/kill2.err" || bad "resume after kill"
grep -q "resuming: $K of $M points already done" "$TMP/kill2.err" && ok "resume log: $K of $M done" || { bad "resume log"; head -3 "$TMP/kill2.err"; }
grep -q "rank 0 computed $((M - K)) points" "$TMP/kill2.err" && ok "resume computed only the $((M - K)) missing" || { bad "resume count"; tail -3 "$TMP/kill2.err"; }
snapshot "$TMP/kill" | grep -F -x -f "$TMP/kill.before" | cmp -s - "$TMP/kill.before" && ok "finished point files untouched (inode, mtime)" || bad "point files rewritten"
cmp -s "$TMP/serial/sensitivity.json" "$TMP/kill/sensitivity.json" && ok "resumed results = uninterrupted" || bad "resumed results differ"

# ---- SIGTERM a serial run part-way: a clean stop (exit 143, no partial
# point file, no results), then the same command resumes to the same results
"$DEMCAL" "${ARGS[@]}" --analytic-delay-s 0.1 --out "$TMP/term" 2> "$TMP/term1.err" &
pid=$!
for _ in $(seq 1 200); do [ "$(npoints "$TMP/term")" -ge 5 ] && break; sleep 0.05; done
kill -TERM $pid; wait $pid; rc=$?
KT=$(npoints "$TMP/term")
[ $rc -eq 143 ] && grep -q "interrupted by signal 15" "$TMP/term1.err" && [ ! -e "$TMP/term/sensitivity.json" ] \
  && ok "SIGTERM after $KT of $M points: exit 143, no results, says how to resume" || { bad "SIGTERM: rc $rc"; tail -3 "$TMP/term1.err"; }
ls -a "$TMP/term/points" | grep -q '\.tmp\.' && bad "SIGTERM left a temporary point file" || ok "SIGTERM: no partial point file"
"$DEMCAL" "${ARGS[@]}" --out "$TMP/term" 2> "$TMP/term2.err" || bad "resume after SIGTERM"
grep -q "resuming: $KT of $M points already done" "$TMP/term2.err" && ok "SIGTERM resume: $KT of $M done" || bad "SIGTERM resume log"
cmp -s "$TMP/serial/sensitivity.json" "$TMP/term/sensitivity.json" && ok "SIGTERM + resume results = uninterrupted" || bad "SIGTERM resumed results differ"

# ---- MPI ----
if ! command -v mpirun > /dev/null 2>&1; then
  echo "FAIL mpirun not found: MPI is a declared dependency (scripts/install_deps.sh installs it)"
  exit 1
fi
MPIRUN=(mpirun --allow-run-as-root --oversubscribe -np 2)
"${MPIRUN[@]}" "$DEMCAL" "${ARGS[@]}" --out "$TMP/mpi" --json > "$TMP/mpi.json" 2> "$TMP/mpi.err" || { bad "mpirun -np 2"; tail -5 "$TMP/mpi.err"; }
if grep -q '"mpi": false' "$TMP/mpi.json"; then
  echo "FAIL demcal built without MPI (ran serially under mpirun): MPI is a declared dependency; configure with MPI found"
  exit 1
fi
cmp -s "$TMP/serial/sensitivity.json" "$TMP/mpi/sensitivity.json" && ok "mpirun -np 2 results = serial" || bad "MPI results differ from serial"
c0=$(sed -n 's/.*rank 0 computed \([0-9]*\) point.*/\1/p' "$TMP/mpi.err"); c1=$(sed -n 's/.*rank 1 computed \([0-9]*\) point.*/\1/p' "$TMP/mpi.err")
[ -n "$c0" ] && [ -n "$c1" ] && [ $((c0 + c1)) -eq "$M" ] && [ "$c1" -gt 0 ] && ok "ranks computed $c0 + $c1 points" || bad "rank split: '$c0' '$c1'"

"${MPIRUN[@]}" "$DEMCAL" "${ARGS[@]}" --stop-after 3 --out "$TMP/resume" --json > "$TMP/r1.json" 2> "$TMP/r1.err" || bad "mpirun --stop-after"
[ "$(npoints "$TMP/resume")" -eq 6 ] && [ ! -e "$TMP/resume/sensitivity.json" ] && grep -q '"complete": false' "$TMP/r1.json" \
  && ok "mpirun --stop-after 3: 6 point files, no results" || bad "stop-after: $(npoints "$TMP/resume") files"
snapshot "$TMP/resume" > "$TMP/resume.before"
sleep 1.1
"${MPIRUN[@]}" "$DEMCAL" "${ARGS[@]}" --out "$TMP/resume" > /dev/null 2> "$TMP/r2.err" || bad "mpirun resume"
grep -q "resuming: 6 of $M points already done" "$TMP/r2.err" && ok "MPI resume log: 6 of $M done" || { bad "MPI resume log"; head -3 "$TMP/r2.err"; }
c0=$(sed -n 's/.*rank 0 computed \([0-9]*\) point.*/\1/p' "$TMP/r2.err"); c1=$(sed -n 's/.*rank 1 computed \([0-9]*\) point.*/\1/p' "$TMP/r2.err")
[ $((c0 + c1)) -eq $((M - 6)) ] && ok "MPI resume computed $c0 + $c1 = only the missing points" || bad "MPI resume counts '$c0' '$c1'"
snapshot "$TMP/resume" | grep -F -x -f "$TMP/resume.before" | cmp -s - "$TMP/resume.before" && ok "finished point files untouched" || bad "point files rewritten"
cmp -s "$TMP/serial/sensitivity.json" "$TMP/resume/sensitivity.json" && ok "MPI resumed results = uninterrupted serial" || bad "MPI resumed results differ"
exit $fail
