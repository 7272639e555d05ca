#!/usr/bin/env bash
# demcal fixed-bed: --help exits 0; bad input exits 2 with a one-line reason
# naming the option; a small bed gives JSON with the contract keys and a
# pressure drop within 10 % of Ergun.
set -u
DEMCAL="$1"; ROOT="$2"
TMP=$(mktemp -d); trap 'rm -rf "$TMP"' EXIT
fail=0
"$DEMCAL" fixed-bed --help >/dev/null 2>&1 || { echo "FAIL help: exit $?"; fail=1; }
bad() {  # name expected-text args...
  local name=$1 want=$2; shift 2
  "$DEMCAL" fixed-bed "$@" >/dev/null 2>"$TMP/err"; local rc=$?
  local msg; msg=$(cat "$TMP/err")
  if [ $rc -ne 2 ]; then echo "FAIL $name: exit $rc (want 2): $msg"; fail=1; return; fi
  case "$msg" in *"$want"*) echo "ok   $name: $msg";; *) echo "FAIL $name: '$want' not in: $msg"; fail=1;; esac
  [ "$(wc -l < "$TMP/err")" -le 1 ] || { echo "FAIL $name: more than one line"; fail=1; }
}
bad negative_velocity superficial_velocity_m_s --column-diameter-m 0.03 --bed-height-m 0.03 --superficial-velocity-m-s -1
bad narrow_column column_diameter_m --column-diameter-m 0.005 --bed-height-m 0.03 --superficial-velocity-m-s 0.3
bad small_cells cell_size_m --column-diameter-m 0.03 --bed-height-m 0.03 --superficial-velocity-m-s 0.3 --cell-size-m 0.003
bad unknown_drag stokes --column-diameter-m 0.03 --bed-height-m 0.03 --superficial-velocity-m-s 0.3 --drag stokes
bad unknown_mapping nearest --column-diameter-m 0.03 --bed-height-m 0.03 --superficial-velocity-m-s 0.3 --mapping nearest
bad missing_option bed-height --column-diameter-m 0.03 --superficial-velocity-m-s 0.3
bad cut_faces cut_faces --column-diameter-m 0.03 --bed-height-m 0.03 --superficial-velocity-m-s 0.3 --cut-faces half
bad kernel_cells cell_size_m --column-diameter-m 0.03 --bed-height-m 0.03 --superficial-velocity-m-s 0.3 --mapping kernel --cell-size-m 0.001

"$DEMCAL" fixed-bed --column-diameter-m 0.03 --bed-height-m 0.05 --superficial-velocity-m-s 0.4 --json \
  --fields "$TMP/fields" > "$TMP/out.json" 2>"$TMP/err"
rc=$?
if [ $rc -ne 0 ]; then echo "FAIL run: exit $rc: $(cat "$TMP/err")"; fail=1; else
  /usr/bin/python3 - "$TMP/out.json" <<'PY' || fail=1
import json, sys
j = json.load(open(sys.argv[1]))
for k in ("pressure_drop_pa", "bed_voidage", "ergun_pa"):
    assert k in j, "missing key " + k
err = j["pressure_drop_pa"] / j["ergun_pa"] - 1
assert 0.3 < j["bed_voidage"] < 0.55, j
assert abs(err) < 0.10, "dp/Ergun - 1 = %.3f" % err
assert j["turbulence_model"] == "laminar"
print("ok   run: dp %.2f Pa, Ergun %.2f Pa (%+.1f %%), voidage %.4f" % (j["pressure_drop_pa"], j["ergun_pa"], 100 * err, j["bed_voidage"]))
PY
  [ -s "$TMP/fields.h5" ] && grep -q 3DCoRectMesh "$TMP/fields.xmf" || { echo "FAIL fields: no HDF5/XDMF output"; fail=1; }
fi
exit $fail
