#!/usr/bin/env bash
# demcal spout --protocol holds on a tiny real coupled bed (400 parcels of
# 1.5 d, shortened holds of 0.005 s blocks): the files of the contract come
# from the CFD-DEM path (start states, per-hold records and series, holds.csv,
# result.json with u_ms_estimates, the plot); a study stopped after its first
# round (exit 3) resumes from the saved start states and computes only the
# missing holds; under mpirun -np 2 rank 0 makes the start states and both
# ranks run a CFD-DEM hold; SIGTERM inside a hold writes the hold's
# checkpoint and exits 143, and the rerun continues that hold. Slow label (a
# few CFD-DEM holds).
set -u
DEMCAL="$1"; ROOT="$2"
PY=/usr/bin/python3
TMP=$(mktemp -d); trap 'rm -rf "$TMP"' EXIT
export OMP_NUM_THREADS=1 OMP_WAIT_POLICY=passive
COMMON=(spout --protocol holds --params "$ROOT/experiments_data/parameter_sets/measured.toml"
      --geometry "$ROOT/experiments_data/spouted_bed/geometry.toml" --load-g 400 --particles 400 --coarse-grain 1.5
      --cell-size-m 0.00879 --coupling-interval 8 --develop-time 0.02 --hold-period 0.005 --hold-settle 0.005
      --hold-blocks 4 --hold-extension-blocks 1 --start-states 2 --start-spacing 0.005)
ARGS=("${COMMON[@]}" --max-holds 3 --out "$TMP/h")
fail=0
ok() { echo "ok   $*"; }
bad() { echo "FAIL $*"; fail=1; }
"$DEMCAL" "${ARGS[@]}" --stop-after-rounds 1 --no-plots --json > "$TMP/1.json" 2> "$TMP/1.err"; rc=$?
[ $rc -eq 3 ] && grep -q '"complete": false' "$TMP/1.json" && ok "first round: exit 3, complete false" || { bad "first round rc $rc"; tail -5 "$TMP/1.err"; }
for f in start/start.json start/state_0.dem.h5 start/state_1.gas.h5 holds/hold_0000.json holds/hold_0000_series.csv holds.csv result.json; do
  [ -s "$TMP/h/$f" ] && ok "file $f" || bad "missing $f"
done
"$DEMCAL" "${ARGS[@]}" --json > "$TMP/2.json" 2> "$TMP/2.err"; rc=$?
[ $rc -eq 0 ] && ok "resumed study exits 0" || { bad "resume rc $rc"; tail -5 "$TMP/2.err"; }
grep -q "developed-spouting start read from" "$TMP/2.err" && ok "start states reused" || bad "start not reused"
grep -q "1 finished hold found" "$TMP/2.err" && ok "1 finished hold found" || bad "resume log"
c=$(sed -n 's/.*rank 0 computed \([0-9]*\) hold.*/\1/p' "$TMP/2.err")
[ "$c" = "2" ] && ok "resume computed the 2 missing holds" || bad "resume computed '$c'"
$PY - "$TMP/2.json" "$TMP/h" <<'PY' && ok "contract on the CFD-DEM path" || bad "contract"
import json, sys, csv, os
j = json.load(open(sys.argv[1])); d = sys.argv[2]
assert j == json.load(open(d + "/result.json")) or j["u_ms_estimates"] == json.load(open(d + "/result.json"))["u_ms_estimates"]
assert [e["criterion"] for e in j["u_ms_estimates"]] == ["fountain", "channel", "pressure"]
assert j["complete"] and j["n_holds"] == 3 and j["reduced_run"] is True and j["start"]["dp_reference_pa"] != 0
rows = list(csv.DictReader(open(d + "/holds.csv")))
assert len(rows) == 3 and all(float(r["duration_s"]) > 0 for r in rows), rows
for r in rows:
    s = list(csv.reader(open(d + "/holds/hold_%04d_series.csv" % int(r["index"]))))
    assert s[0] == ["time_s", "u_m_s", "dp_pa", "fountain_height_m", "fountain_mass_kg", "channel_solid_fraction"] and len(s) > 10
    assert all(float(x[1]) == float(r["u_m_s"]) for x in s[1:])
if "plot_png" in j and j["plot_png"]:
    assert os.path.getsize(j["plot_png"]) > 0
PY
# ---- SIGTERM inside a hold: its checkpoint is written, exit 143; the rerun continues the hold ----
LONG=()  # COMMON with a longer hold (CLI11 takes an option once)
skip=0
for a in "${COMMON[@]}"; do
  if [ $skip -eq 1 ]; then skip=0; continue; fi
  case "$a" in --hold-blocks|--hold-extension-blocks) skip=1; continue ;; esac
  LONG+=("$a")
done
LONG+=(--hold-blocks 60 --hold-extension-blocks 0 --max-holds 2 --hold-checkpoint-every 2 --no-plots --out "$TMP/k")
"$DEMCAL" "${LONG[@]}" --json > "$TMP/k1.json" 2> "$TMP/k1.err" & pid=$!
for _ in $(seq 1 600); do grep -q "rank 0: hold 0 (" "$TMP/k1.err" 2>/dev/null && break; sleep 0.2; done
for _ in $(seq 1 600); do [ -s "$TMP/k/holds/hold_0000_ckpt.state.json" ] && break; sleep 0.2; done
kill -TERM $pid; wait $pid; rc=$?
[ $rc -eq 143 ] && grep -q "interrupted (signal 15)" "$TMP/k1.err" && [ -s "$TMP/k/holds/hold_0000_ckpt.state.json" ] \
  && [ ! -e "$TMP/k/holds/hold_0000.json" ] && ok "SIGTERM in a hold: exit 143, the hold's checkpoint kept" \
  || { bad "SIGTERM in a hold: rc $rc"; tail -5 "$TMP/k1.err"; }
"$DEMCAL" "${LONG[@]}" --json > "$TMP/k2.json" 2> "$TMP/k2.err"; rc=$?
[ $rc -eq 0 ] && grep -q "hold 0: continued from its checkpoint" "$TMP/k2.err" && [ -s "$TMP/k/holds/hold_0000.json" ] \
  && [ ! -e "$TMP/k/holds/hold_0000_ckpt.state.json" ] && ok "the rerun continues the hold from its checkpoint and finishes" \
  || { bad "rerun after SIGTERM: rc $rc"; tail -5 "$TMP/k2.err"; }
# ---- MPI: rank 0 prepares the start, rank 1 reads it after the barrier ----
if command -v mpirun > /dev/null 2>&1; then
  mpirun --allow-run-as-root --oversubscribe -np 2 "$DEMCAL" "${COMMON[@]}" --out "$TMP/m" --max-holds 2 --no-plots --json > "$TMP/m.json" 2> "$TMP/m.err"; rc=$?
  c0=$(sed -n 's/.*rank 0 computed \([0-9]*\) hold.*/\1/p' "$TMP/m.err"); c1=$(sed -n 's/.*rank 1 computed \([0-9]*\) hold.*/\1/p' "$TMP/m.err")
  [ $rc -eq 0 ] && [ "$c0" = "1" ] && [ "$c1" = "1" ] && grep -q '"mpi": true' "$TMP/m.json" && [ -s "$TMP/m/holds/hold_0001_series.csv" ] \
    && ok "mpirun -np 2: one CFD-DEM hold per rank from the shared start" || { bad "mpirun: rc $rc, '$c0' '$c1'"; tail -5 "$TMP/m.err"; }
else
  bad "mpirun not found: MPI is a declared dependency"
fi
exit $fail
