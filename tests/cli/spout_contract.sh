#!/usr/bin/env bash
# demcal spout: bad options exit 2 naming the option and the rule; a tiny
# coarse-grained run (400 parcels, 0.07 s of ramp) writes the contract files
# (curve.csv, series.csv, plane_solid_fraction.csv, result.json with
# u_ms_m_s and the two pressure drops, reduced_run true for coarse grain);
# a run stopped part-way (--stop-at, exit 3) and resumed gives the same
# curve as the uninterrupted run, bit for bit (restart is exact).
set -u
DEMCAL="$1"; ROOT="$2"
TMP=$(mktemp -d); trap 'rm -rf "$TMP"' EXIT
export OMP_NUM_THREADS=1 OMP_WAIT_POLICY=passive
PARAMS=(--params "$ROOT/experiments_data/parameter_sets/measured.toml")
fail=0
bad() {  # name expected-text args...
  local name=$1 want=$2; shift 2
  "$DEMCAL" spout "${PARAMS[@]}" "$@" >/dev/null 2>"$TMP/err"; local rc=$?
  local msg; msg=$(cat "$TMP/err")
  if [ $rc -ne 2 ]; then echo "FAIL $name: exit $rc (want 2): $msg"; fail=1; return; fi
  case "$msg" in *"$want"*) echo "ok   $name: $msg";; *) echo "FAIL $name: '$want' not in: $msg"; fail=1;; esac
}
bad load_g "load_g" --load-g 250 --out "$TMP/x" --no-plots
bad protocol "--protocol" --protocol sideways --out "$TMP/x" --no-plots
bad missing_bed "not found" --bed "$TMP/none.h5" --out "$TMP/x" --no-plots
bad u_high "u_high_m_s" --u-low 10 --u-high 9 --out "$TMP/x" --no-plots
bad drag "drag" --drag-law stokes --out "$TMP/x" --no-plots
bad coarse "coarse_grain_ratio" --coarse-grain 0.5 --out "$TMP/x" --no-plots

TINY=("${PARAMS[@]}" --load-g 400 --particles 400 --coarse-grain 1.5 --cell-size-m 0.00879 --coupling-interval 8 --u-low 8 --u-high 9
      --rate 40 --start-time 0.01 --hold 0.01 --bin-width 0.5 --checkpoint-every 0.02 --no-plots --no-fields)
"$DEMCAL" spout "${TINY[@]}" --out "$TMP/a" --json > "$TMP/a.json" 2> "$TMP/a.log"; rc=$?
if [ $rc -ne 0 ]; then echo "FAIL tiny run: exit $rc"; tail -5 "$TMP/a.log"; exit 1; fi
for f in curve.csv series.csv plane_solid_fraction.csv result.json bed_checkpoint.h5 timings.json; do
  [ -s "$TMP/a/$f" ] && echo "ok   file $f" || { echo "FAIL missing $f"; fail=1; }
done
/usr/bin/python3 - "$TMP/a/result.json" "$TMP/a/curve.csv" <<'PY' || fail=1
import json, sys, csv
r = json.load(open(sys.argv[1]))
for k in ("u_ms_m_s", "dp_peak_pa", "dp_stable_pa", "reduced_run", "turbulence_model", "reference_measured_u_ms_m_s"):
    assert k in r, f"result.json lacks {k}"
assert set(r["u_ms_m_s"]) == {"pressure_falling_branch", "solid_fraction_channel"}, r["u_ms_m_s"]
assert r["reduced_run"] is True and r["coarse_grain_ratio"] == 1.5
assert r["reference_measured_u_ms_m_s"] == 14.83
rows = [row for row in csv.reader(l for l in open(sys.argv[2]) if not l.startswith("#"))]
branches = {row[0] for row in rows[1:]}
assert {"rising", "falling"} <= branches, branches
# the pressure drop of a bed with air flowing up through it is positive
assert all(float(row[2]) > 0 for row in rows[1:]), rows
print("ok   result.json and curve.csv contract;", len(rows) - 1, "bins; dp_peak", r["dp_peak_pa"])
PY
# --packed-bed-path (issue 13's path for the whole run): runs from the same
# bed, says so in result.json (mapping kernel, the resolved cell size)
"$DEMCAL" spout "${TINY[@]}" --out "$TMP/p" --bed "$TMP/a/bed_checkpoint.h5" --packed-bed-path --json > "$TMP/p.json" 2> "$TMP/p.log"; rc=$?
if [ $rc -eq 0 ] && /usr/bin/python3 -c "
import json
r = json.load(open('$TMP/p/result.json'))
assert r['packed_bed_path'] is True and r['mapping'] == 'kernel', (r['packed_bed_path'], r['mapping'])
assert abs(r['cell_size_m'] - 0.00879) < 1e-12, r['cell_size_m']
a = json.load(open('$TMP/a/result.json'))
assert a['packed_bed_path'] is False and a['mapping'] == 'trilinear'
"; then echo "ok   --packed-bed-path run and its result.json"; else echo "FAIL --packed-bed-path (rc $rc)"; tail -3 "$TMP/p.log"; fail=1; fi
# --reanalyse: the criteria again on the finished run's curve.csv, result.json
# updated, the first kept; a broken curve.csv exits 2 naming file, line, column
"$DEMCAL" spout --reanalyse "$TMP/a" --channel-closed-bins 1 --json > "$TMP/re.json" 2> "$TMP/re.log"; rc=$?
if [ $rc -eq 0 ] && [ -s "$TMP/a/result.orig.json" ] && /usr/bin/python3 -c "
import json, sys
r = json.load(open('$TMP/re.json')); o = json.load(open('$TMP/a/result.orig.json'))
assert r['reanalysed'] is True and r['criteria']['channel_closed_bins'] == 1
assert abs(r['dp_peak_pa'] - o['dp_peak_pa']) <= 1e-12 * abs(o['dp_peak_pa']) and r['n_particles'] == o['n_particles'], (r['dp_peak_pa'], o['dp_peak_pa'])
"; then echo "ok   --reanalyse"; else echo "FAIL --reanalyse (rc $rc)"; cat "$TMP/re.log"; fail=1; fi
mkdir -p "$TMP/broken" && cp "$TMP/a/result.json" "$TMP/broken/" && sed '3s/^\([a-z]*\),[^,]*,/\1,fast,/' "$TMP/a/curve.csv" > "$TMP/broken/curve.csv"
"$DEMCAL" spout --reanalyse "$TMP/broken" > /dev/null 2> "$TMP/err"; rc=$?
if [ $rc -eq 2 ] && grep -q "curve.csv" "$TMP/err" && grep -q "u_m_s" "$TMP/err" && grep -q "fast" "$TMP/err"; then
  echo "ok   --reanalyse of a broken curve.csv: $(cat "$TMP/err")"; else echo "FAIL broken curve.csv: rc $rc: $(cat "$TMP/err")"; fail=1; fi
# stop part-way, resume, compare
"$DEMCAL" spout "${TINY[@]}" --out "$TMP/b" --bed "$TMP/a/bed_checkpoint.h5" --stop-at 0.03 > /dev/null 2> "$TMP/b1.log"; rc=$?
[ $rc -eq 3 ] && echo "ok   --stop-at exits 3" || { echo "FAIL --stop-at exit $rc"; fail=1; }
"$DEMCAL" spout "${TINY[@]}" --out "$TMP/b" --bed "$TMP/a/bed_checkpoint.h5" --resume > /dev/null 2> "$TMP/b2.log"; rc=$?
grep -q "resumed from" "$TMP/b2.log" && echo "ok   resumed" || { echo "FAIL no resume line"; fail=1; }
if [ $rc -eq 0 ] && cmp -s <(grep -v '^#' "$TMP/a/curve.csv") <(grep -v '^#' "$TMP/b/curve.csv"); then
  echo "ok   stopped + resumed curve identical to the uninterrupted one"
else
  echo "FAIL resumed curve differs (rc $rc)"; diff "$TMP/a/curve.csv" "$TMP/b/curve.csv" | head; fail=1
fi
exit $fail
