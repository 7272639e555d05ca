#!/usr/bin/env bash
# demcal spout --protocol holds with the constructed classifier (--model
# synthetic: seconds, no simulation): bad options exit 2; the output contract
# (u_ms_estimates in stdout JSON and DIR/result.json, DIR/holds.csv columns);
# a study killed with kill -9 resumes without recomputing finished holds
# (log, unchanged inode and mtime of their files) and ends with the holds of
# an uninterrupted study; a 2-rank mpirun gives the holds of a serial run with
# the same holds per round. The real CFD-DEM hold is tested in
# tests/calibration/test_spout_holds_bed.cpp (slow).
set -u
DEMCAL="$1"; ROOT="$2"
PY=/usr/bin/python3
TMP=$(mktemp -d); trap 'rm -rf "$TMP"' EXIT
export OMP_NUM_THREADS=1
BASE=(spout --protocol holds --synthetic-u50 12.3 --synthetic-width 0.3 --synthetic-seed 4
      --params "$ROOT/experiments_data/parameter_sets/measured.toml" --geometry "$ROOT/experiments_data/spouted_bed/geometry.toml"
      --load-g 400 --quick --no-plots)
BAD=("${BASE[@]}")
BASE+=(--model synthetic)
fail=0
ok() { echo "ok   $*"; }
bad() { echo "FAIL $*"; fail=1; }
nholds() { ls "$1/holds" 2>/dev/null | grep -c '^hold_[0-9]*\.json$'; }
snapshot() { (cd "$1/holds" && for f in hold_*.json; do echo "$f $(stat -c '%i %.Y' "$f" 2>/dev/null || stat -c '%i %Y' "$f")"; done); }
strip_wall() { cut -d, -f1-15 "$1"; }   # holds.csv without wall_s

for spec in "--max-holds 1|--max-holds" "--hold-blocks 2|--hold-blocks" "--model nonsense|--model" "--u-low 12 --u-high 10|--u-high"; do
  args=${spec%%|*}; want=${spec##*|}
  case "$args" in --model*) ;; *) args="--model synthetic $args";; esac
  "$DEMCAL" "${BAD[@]}" $args --out "$TMP/bad" > /dev/null 2> "$TMP/bad.err"; rc=$?
  [ $rc -eq 2 ] && grep -q -- "$want" "$TMP/bad.err" && ok "bad $args exits 2: $(tail -1 "$TMP/bad.err")" || { bad "$args: rc $rc"; cat "$TMP/bad.err"; }
done

# ---- uninterrupted reference, and the contract ----
"$DEMCAL" "${BASE[@]}" --max-holds 14 --out "$TMP/ref" --json > "$TMP/ref.json" 2> "$TMP/ref.err" || { bad "reference run"; tail -5 "$TMP/ref.err"; }
$PY - "$TMP/ref.json" "$TMP/ref/result.json" "$TMP/ref/holds.csv" <<'PY' && ok "contract: u_ms_estimates (stdout = result.json), holds.csv columns, 14 holds" || bad "contract"
import json, sys, csv
out = json.load(open(sys.argv[1])); res = json.load(open(sys.argv[2]))
assert out["u_ms_estimates"] == res["u_ms_estimates"]
est = out["u_ms_estimates"]
assert [e["criterion"] for e in est] == ["fountain", "channel", "pressure"], est
for e in est:
    for k in ("u_ms_m_s", "ci95_m_s", "n_holds", "transition_width_m_s"):
        assert k in e, (k, e)
    assert e["n_holds"] == 14
    if e["u_ms_m_s"] is None:
        assert e["reason"], e
    else:
        lo, hi = e["ci95_m_s"]
        assert lo <= e["u_ms_m_s"] <= hi and e["transition_width_m_s"] > 0, e
rows = list(csv.DictReader(open(sys.argv[3])))
want = ["index", "u_m_s", "start_state", "duration_s", "extension_blocks", "fountain", "channel", "pressure", "dp_mean_pa",
        "fountain_height_m", "fountain_mass_kg", "channel_solid_fraction", "stationary_fountain", "stationary_channel",
        "stationary_pressure", "wall_s"]
assert list(rows[0].keys()) == want, list(rows[0].keys())
assert len(rows) == 14 and {r["fountain"] for r in rows} <= {"spouting", "not_spouting", "undecided"}
assert out["complete"] is True and out["protocol"] == "holds"
PY

# ---- kill -9 part-way, then resume ----
"$DEMCAL" "${BASE[@]}" --max-holds 14 --synthetic-delay-s 0.4 --out "$TMP/k" > /dev/null 2> "$TMP/k1.err" &
pid=$!
for i in $(seq 1 200); do [ "$(nholds "$TMP/k")" -ge 5 ] && break; sleep 0.05; done
kill -9 $pid 2>/dev/null; wait $pid 2>/dev/null
n1=$(nholds "$TMP/k")
[ "$n1" -ge 5 ] && [ "$n1" -lt 14 ] && ok "killed with $n1 of 14 holds finished" || bad "kill: $n1 holds"
snapshot "$TMP/k" > "$TMP/k.before"
sleep 1.1
"$DEMCAL" "${BASE[@]}" --max-holds 14 --out "$TMP/k" --json > "$TMP/k2.json" 2> "$TMP/k2.err"; rc=$?
[ $rc -eq 0 ] && ok "resumed run exits 0" || { bad "resume rc $rc"; tail -5 "$TMP/k2.err"; }
grep -q "$n1 finished holds found" "$TMP/k2.err" && ok "resume log: $n1 finished holds found" || { bad "resume log"; head -3 "$TMP/k2.err"; }
c=$(sed -n 's/.*rank 0 computed \([0-9]*\) hold.*/\1/p' "$TMP/k2.err")
[ "$c" = "$((14 - n1))" ] && ok "resume computed only the $c missing holds" || bad "resume computed '$c' holds (want $((14 - n1)))"
snapshot "$TMP/k" | head -n "$n1" | cmp -s - "$TMP/k.before" && ok "finished hold files untouched (inode, mtime)" || bad "finished hold files changed"
cmp -s <(strip_wall "$TMP/ref/holds.csv") <(strip_wall "$TMP/k/holds.csv") && ok "killed + resumed holds = uninterrupted holds" || { bad "holds differ after resume"; diff <(strip_wall "$TMP/ref/holds.csv") <(strip_wall "$TMP/k/holds.csv") | head; }

# ---- stop after rounds: exit 3, complete false ----
"$DEMCAL" "${BASE[@]}" --max-holds 14 --stop-after-rounds 2 --out "$TMP/s" --json > "$TMP/s.json" 2> /dev/null; rc=$?
[ $rc -eq 3 ] && [ "$(nholds "$TMP/s")" -eq 2 ] && grep -q '"complete": false' "$TMP/s.json" && ok "--stop-after-rounds 2: exit 3, 2 holds" || bad "stop-after-rounds: rc $rc, $(nholds "$TMP/s") holds"

# ---- MPI ----
if ! command -v mpirun > /dev/null 2>&1; then
  echo "FAIL mpirun not found: MPI is a declared dependency (scripts/install_deps.sh installs it)"
  exit 1
fi
MPIRUN=(mpirun --allow-run-as-root --oversubscribe -np 2)
"$DEMCAL" "${BASE[@]}" --max-holds 14 --hold-batch 2 --out "$TMP/serial2" > /dev/null 2> "$TMP/s2.err" || bad "serial batch 2"
"${MPIRUN[@]}" "$DEMCAL" "${BASE[@]}" --max-holds 14 --out "$TMP/mpi" --json > "$TMP/mpi.json" 2> "$TMP/mpi.err" || { bad "mpirun -np 2"; tail -5 "$TMP/mpi.err"; }
if grep -q '"mpi": false' "$TMP/mpi.json"; then
  echo "FAIL demcal built without MPI (ran serially under mpirun)"; exit 1
fi
cmp -s <(strip_wall "$TMP/serial2/holds.csv") <(strip_wall "$TMP/mpi/holds.csv") && ok "mpirun -np 2 holds = serial with 2 holds per round" || bad "MPI holds differ"
c0=$(sed -n 's/.*rank 0 computed \([0-9]*\) hold.*/\1/p' "$TMP/mpi.err"); c1=$(sed -n 's/.*rank 1 computed \([0-9]*\) hold.*/\1/p' "$TMP/mpi.err")
[ -n "$c0" ] && [ -n "$c1" ] && [ $((c0 + c1)) -eq 14 ] && [ "$c1" -gt 0 ] && ok "ranks computed $c0 + $c1 holds" || bad "rank split: '$c0' '$c1'"
exit $fail
