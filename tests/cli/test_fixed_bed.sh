#!/usr/bin/env bash
# demcal fixed-bed: --help exits 0; bad input exits 2 with a one-line reason
# naming the option; a small bed gives JSON with the contract keys and a
# pressure drop within 10 % of Ergun; the packed-bed path's options (session
# 11) are echoed and a narrow bed on that path is within 5 % of Ergun x
# Eisfeld & Schnitzlein.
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
# The packed-bed path's options (session 11, issue 13 point 1).
bad wall_drag wall-drag --column-diameter-m 0.03 --bed-height-m 0.03 --superficial-velocity-m-s 0.3 --wall-drag walls
bad particle_voidage particle_voidage --column-diameter-m 0.03 --bed-height-m 0.03 --superficial-velocity-m-s 0.3 --particle-voidage mean
bad particle_voidage_length particle_voidage_length_m --column-diameter-m 0.03 --bed-height-m 0.03 --superficial-velocity-m-s 0.3 --particle-voidage centred --particle-voidage-length-m -0.001
bad particle_voidage_length_unused particle_voidage_length_m --column-diameter-m 0.03 --bed-height-m 0.03 --superficial-velocity-m-s 0.3 --particle-voidage-length-m 0.006
bad kernel_side_wall kernel-side-wall --column-diameter-m 0.03 --bed-height-m 0.03 --superficial-velocity-m-s 0.3 --mapping kernel --kernel-side-wall mirror
bad side_wall_without_kernel "needs --mapping kernel" --column-diameter-m 0.03 --bed-height-m 0.03 --superficial-velocity-m-s 0.3 --kernel-side-wall image
bad face_drag face_drag --column-diameter-m 0.03 --bed-height-m 0.03 --superficial-velocity-m-s 0.3 --face-drag harmonic
bad drag_evaluation drag_evaluation --column-diameter-m 0.03 --bed-height-m 0.03 --superficial-velocity-m-s 0.3 --drag-evaluation cell
# Sessions 15-16: the centred voidage's volume rule (point | sphere | voronoi).
bad particle_voidage_volume particle_voidage_volume --column-diameter-m 0.03 --bed-height-m 0.03 --superficial-velocity-m-s 0.3 --particle-voidage centred --particle-voidage-volume cells
bad voronoi_without_centred "needs particle_voidage centred" --column-diameter-m 0.03 --bed-height-m 0.03 --superficial-velocity-m-s 0.3 --particle-voidage-volume voronoi
# Session 16 (continued): the wall term's voidage and the end layers (docs/cfd.md).
bad wall_drag_voidage "must be particle or slab" --column-diameter-m 0.03 --bed-height-m 0.03 --superficial-velocity-m-s 0.3 --wall-drag particle --drag-evaluation resistance --wall-drag-voidage mean
bad slab_without_particle_wall "needs wall_drag particle and drag_evaluation resistance" --column-diameter-m 0.03 --bed-height-m 0.03 --superficial-velocity-m-s 0.3 --wall-drag-voidage slab
bad slab_without_resistance "needs wall_drag particle and drag_evaluation resistance" --column-diameter-m 0.03 --bed-height-m 0.03 --superficial-velocity-m-s 0.3 --wall-drag particle --wall-drag-voidage slab
bad ends_without_voronoi "needs particle_voidage_volume voronoi" --column-diameter-m 0.03 --bed-height-m 0.03 --superficial-velocity-m-s 0.3 --particle-voidage centred --particle-voidage-ends-m 0.003
bad ends_negative particle_voidage_ends_m --column-diameter-m 0.03 --bed-height-m 0.03 --superficial-velocity-m-s 0.3 --particle-voidage centred --particle-voidage-volume voronoi --particle-voidage-ends-m -0.003
# Session 17: the surface cells' top (centre | own), only with voronoi.
bad cell_top "must be centre or own" --column-diameter-m 0.03 --bed-height-m 0.03 --superficial-velocity-m-s 0.3 --particle-voidage centred --particle-voidage-volume voronoi --particle-voidage-cell-top highest
bad cell_top_without_voronoi "needs particle_voidage_volume voronoi" --column-diameter-m 0.03 --bed-height-m 0.03 --superficial-velocity-m-s 0.3 --particle-voidage centred --particle-voidage-cell-top own
bad axial_without_voronoi "needs particle_voidage_volume voronoi" --column-diameter-m 0.03 --bed-height-m 0.03 --superficial-velocity-m-s 0.3 --particle-voidage centred --particle-voidage-axial-length-m 0.0015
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

# The packed-bed path of docs/cfd.md "Session 10" through the command: D/d
# 8.0 (D = 0.0234 m), H 2 cm, Re_p 58.5 (U 0.3 m/s), default grid (3 d).
# Reference: Ergun at the bed's voidage x the Eisfeld & Schnitzlein (2001)
# wall factor (D/d < 20), the issue's 5 %; measured -1.0 % in session 10
# (fixed_bed_table, same packing, seed 2026). The JSON echoes the options.
"$DEMCAL" fixed-bed --column-diameter-m 0.0234 --bed-height-m 0.02 --superficial-velocity-m-s 0.3 --json \
  --mapping kernel --cut-faces open --face-drag series --drag-evaluation resistance --wall-drag particle \
  --particle-voidage centred --kernel-side-wall image > "$TMP/path.json" 2>"$TMP/err"
rc=$?
if [ $rc -ne 0 ]; then echo "FAIL path run: exit $rc: $(cat "$TMP/err")"; fail=1; else
  grep -q "packed-bed path: face drag series, drag evaluation resistance, wall drag particle, particle voidage centred" "$TMP/err" \
    || { echo "FAIL path run: options not printed: $(cat "$TMP/err")"; fail=1; }
  /usr/bin/python3 - "$TMP/path.json" <<'PY' || fail=1
import json, sys
j = json.load(open(sys.argv[1]))
want = {"mapping": "kernel", "cut_faces": "open", "face_drag": "series", "drag_evaluation": "resistance",
        "wall_drag": "particle", "particle_voidage": "centred", "kernel_side_wall": "image"}
for k, v in want.items():
    assert j.get(k) == v, "%s = %r, want %r" % (k, j.get(k), v)
d = 2.93e-3
assert abs(j["particle_voidage_length_m"] / (2 * d) - 1) < 1e-9, j["particle_voidage_length_m"]
assert abs(j["kernel_length_m"] / (2 * d) - 1) < 1e-9, j["kernel_length_m"]
assert j["clamped_cells"] == 0, j["clamped_cells"]
assert j["converged"]
err = j["pressure_drop_pa"] / j["ergun_wall_corrected_pa"] - 1
assert abs(err) < 0.05, "dp/(Ergun x E&S) - 1 = %.4f" % err
print("ok   path run: dp %.2f Pa, Ergun x E&S %.2f Pa (%+.1f %%), voidage %.4f" % (j["pressure_drop_pa"], j["ergun_wall_corrected_pa"], 100 * err, j["bed_voidage"]))
PY
fi
# Session 16: the same bed with --particle-voidage-volume voronoi (radical-
# Voronoi cells, docs/cfd.md "Session 16"), then with the wall term at the
# slab voidage as well (--wall-drag-voidage slab, "Session 16 (continued)"):
# the JSON echoes the option, the run converges, and dp against Ergun x E&S
# over the axial profile is checked to 1.5 points of what it was on this bed
# (seed 2026): -4.6 % and -1.25 % (a regression guard, not the issue's 5 %).
# check_dev NAME JSON_KEY VALUE EXPECTED_DEV OPTION...
check_dev() {
  local name=$1 key=$2 value=$3 expect=$4
  shift 4
  "$DEMCAL" fixed-bed --column-diameter-m 0.0234 --bed-height-m 0.02 --superficial-velocity-m-s 0.3 --json \
    --mapping kernel --cut-faces open --face-drag series --drag-evaluation resistance --wall-drag particle \
    --particle-voidage centred --kernel-side-wall image "$@" > "$TMP/$name.json" 2>"$TMP/err"
  local rc=$?
  if [ $rc -ne 0 ]; then echo "FAIL $name run: exit $rc: $(cat "$TMP/err")"; fail=1; return; fi
  /usr/bin/python3 - "$TMP/$name.json" "$name" "$key" "$value" "$expect" <<'PY' || fail=1
import json, sys
path, name, key, value, expect = sys.argv[1:6]
j = json.load(open(path))
assert j[key] == value, (key, j[key])
assert j["converged"] and j["clamped_cells"] == 0
err = j["pressure_drop_pa"] / j["ergun_axial_wall_corrected_pa"] - 1
assert abs(err - float(expect)) < 0.015, "%s: dp/(Ergun x E&S, axial) - 1 = %.4f" % (name, err)
print("ok   %s run: dp %.2f Pa, Ergun x E&S over the axial profile %.2f Pa (%+.1f %%)" % (name, j["pressure_drop_pa"], j["ergun_axial_wall_corrected_pa"], 100 * err))
PY
}
check_dev voronoi particle_voidage_volume voronoi -0.046 --particle-voidage-volume voronoi
check_dev slab wall_drag_voidage slab -0.0125 --particle-voidage-volume voronoi --wall-drag-voidage slab
# Session 17: the surface cells cut at their own sphere's top
# (--particle-voidage-cell-top own, docs/cfd.md "Session 17"), alone and
# with the end layers kept apart (d): -2.84 % and -0.54 % on this bed when
# written (the bench's fixed_bed_table gave the same figures), guarded to
# 1.5 points as above.
check_dev own_top particle_voidage_cell_top own -0.0284 --particle-voidage-volume voronoi --wall-drag-voidage slab --particle-voidage-cell-top own
check_dev own_top_ends particle_voidage_cell_top own -0.0054 --particle-voidage-volume voronoi --wall-drag-voidage slab --particle-voidage-cell-top own --particle-voidage-ends-m 0.00293
exit $fail
