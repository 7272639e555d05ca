#!/usr/bin/env bash
# demcal gci: --help exits 0; bad options exit 2 with a one-line reason
# naming the key; a tiny run (3 coarse grids, a few steps) writes JSON with
# the table, the GCI block and the picked grid, to stdout and to --out.
set -u
DEMCAL="$1"; ROOT="$2"
TMP=$(mktemp -d); trap 'rm -rf "$TMP"' EXIT
GEO="$ROOT/experiments_data/spouted_bed/geometry.toml"
fail=0
"$DEMCAL" gci --help >/dev/null 2>&1 || { echo "FAIL help"; fail=1; }
bad() {  # name expected-text args...
  local name=$1 want=$2; shift 2
  "$DEMCAL" gci --geometry "$GEO" "$@" >/dev/null 2>"$TMP/err"; local rc=$?
  local msg; msg=$(cat "$TMP/err")
  if [ $rc -ne 2 ]; then echo "FAIL $name: exit $rc (want 2): $msg"; fail=1; return; fi
  case "$msg" in *"$want"*) echo "ok   $name: $msg";; *) echo "FAIL $name: '$want' not in: $msg"; fail=1;; esac
  [ "$(wc -l < "$TMP/err")" -le 1 ] || { echo "FAIL $name: more than one line"; fail=1; }
}
bad equal_cells cell_sizes_m --cell-sizes-m 0.01 0.01 0.011
bad negative_velocity inlet_velocity_m_s --inlet-velocity-m-s -1
bad window average_time_s --simulated-time-s 0.001 --average-time-s 0.002
bad solver pressure_solver --pressure-solver lu
bad packed_path_without_bed packed_bed_path --packed-bed-path
bad bed_missing "does not exist" --bed "$TMP/no_such_bed.h5"
printf 'not hdf5\n' > "$TMP/not_a_bed.h5"
bad bed_not_hdf5 "frozen bed" --bed "$TMP/not_a_bed.h5"
bad bed_load load_g --bed "$TMP/not_a_bed.h5" --load-g 250
bad bed_drag drag_law --bed "$TMP/not_a_bed.h5" --drag-law stokes_only
"$DEMCAL" gci --geometry "$GEO" --cell-sizes-m 0.00879 0.0098 0.0108 --simulated-time-s 0.0004 --average-time-s 0.0002 \
  --quiet --json --out "$TMP/gci.json" > "$TMP/out.json" 2>"$TMP/err"
rc=$?
if [ $rc -ne 0 ]; then echo "FAIL run: exit $rc: $(cat "$TMP/err")"; fail=1; else
  /usr/bin/python3 - "$TMP/out.json" "$TMP/gci.json" <<'PY' || fail=1
import json, sys
a = json.load(open(sys.argv[1])); b = json.load(open(sys.argv[2]))
assert a == b, "stdout and --out differ"
assert a["response"] == "inlet_pressure_pa"
assert len(a["grids"]) == 3 and a["grids"][0]["cell_size_m"] < a["grids"][2]["cell_size_m"]
for k in ("observed_order", "extrapolated", "gci_fine21", "asymptotic_ratio", "convergence", "r21", "r32"):
    assert k in a["gci"], "missing gci key " + k
    assert k in a["section_drop"]["gci"], "missing section_drop gci key " + k
assert all("section_drop_pa" in g for g in a["grids"])
assert a["section_drop"]["picked_cell_size_m"] in [g["cell_size_m"] for g in a["grids"]]
assert a["gci"]["convergence"] in ("monotonic", "oscillatory", "divergent", "exact")
assert a["picked_cell_size_m"] in [g["cell_size_m"] for g in a["grids"]]
print("ok   run: convergence %s, picked %.4g m" % (a["gci"]["convergence"], a["picked_cell_size_m"]))
PY
fi
exit $fail
