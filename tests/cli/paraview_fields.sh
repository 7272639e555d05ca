#!/usr/bin/env bash
# The fields users open in ParaView (issue 15): a tiny coarse-grained spout
# run (400 parcels filled, then 5 ms of gas at 8 m/s) writes gas_final.xmf/.h5 and particles_final.xmf/.h5; pvpython (Debian
# `paraview`) opens both with its XDMF 3 reader and reads the arrays back:
#  - particles: 400 points (the --particles given), radius_m equal to the
#    coarse-grained radius 1.5 x 2.93 mm / 2 = 2.1975 mm (to 1e-12 relative:
#    the value is stored, not computed), velocity_m_s and
#    angular_velocity_rad_s as 3-component arrays, every position inside the
#    vessel's bounding cylinder (radius 0.1075 m, the geometry file's largest);
#  - gas: cell arrays fluid_fraction (in [0, 1]), pressure_pa, open_fraction
#    (in [0, 1]), velocity_m_s (3 components); the cell count equals the
#    grid's in the XDMF topology.
# Then /usr/bin/python3 with h5py (Debian python3-h5py) reads the HDF5
# attributes: every dataset of both files has `units` equal to the SI unit
# of its name (m, m/s, rad/s, 1, Pa, s); the root attribute
# parameter_set_toml parses (tomllib) to the six coefficients of the
# measured.toml given to the run, and parameter_set_path is that path.
# Skips (77) with a message when pvpython is absent.
set -u
DEMCAL="$1"; ROOT="$2"
command -v pvpython > /dev/null || { echo "SKIP: pvpython not found (Debian packages paraview and python3-paraview: scripts/install_deps.sh --viewers)"; exit 77; }
TMP=$(mktemp -d); trap 'rm -rf "$TMP"' EXIT
export OMP_NUM_THREADS=1 OMP_WAIT_POLICY=passive
"$DEMCAL" spout --params "$ROOT/experiments_data/parameter_sets/measured.toml" --load-g 400 --particles 400 \
  --coarse-grain 1.5 --cell-size-m 0.00879 --coupling-interval 8 --protocol points --velocities 8 --point-time 0.005 \
  --average-time 0.0025 --checkpoint-every 0 --no-plots --out "$TMP/a" > /dev/null 2> "$TMP/a.log" \
  || { echo "FAIL tiny run"; tail -5 "$TMP/a.log"; exit 1; }
ls "$TMP/a"/gas_final.xmf "$TMP/a"/particles_final.xmf > /dev/null || exit 1
cat > "$TMP/check.py" <<'PY'
import sys
from paraview.simple import Xdmf3ReaderS
from paraview import servermanager as sm
d = sys.argv[1]

def fetch(name):
    r = Xdmf3ReaderS(FileName=[d + "/" + name])
    r.UpdatePipeline()
    o = sm.Fetch(r)
    # a temporal collection comes back as one data set or a one-block multiblock
    if o.IsA("vtkMultiBlockDataSet"):
        o = o.GetBlock(0)
    return o

p = fetch("particles_final.xmf")
n = p.GetNumberOfPoints()
assert n == 400, n
pd = p.GetPointData()
for name, comps in (("radius_m", 1), ("velocity_m_s", 3), ("angular_velocity_rad_s", 3)):
    a = pd.GetArray(name)
    assert a is not None, "particles: no array " + name
    assert a.GetNumberOfComponents() == comps and a.GetNumberOfTuples() == n, (name, a.GetNumberOfComponents())
r = pd.GetArray("radius_m")
want = 1.5 * 2.93e-3 / 2
for i in range(n):
    assert abs(r.GetValue(i) - want) <= 1e-12 * want, (i, r.GetValue(i))
for i in range(n):
    x, y, z = p.GetPoint(i)
    assert (x * x + y * y) ** 0.5 < 0.107509 + 1e-9, (i, x, y)
print("ok   particles_final.xmf: %d particles, radius %.4g m, velocity and spin arrays" % (n, want))

g = fetch("gas_final.xmf")
cd = g.GetCellData()
nc = g.GetNumberOfCells()
assert nc > 0
for name, comps in (("fluid_fraction", 1), ("pressure_pa", 1), ("open_fraction", 1), ("velocity_m_s", 3)):
    a = cd.GetArray(name)
    assert a is not None, "gas: no cell array " + name
    assert a.GetNumberOfComponents() == comps and a.GetNumberOfTuples() == nc, (name, a.GetNumberOfTuples(), nc)
for name in ("fluid_fraction", "open_fraction"):
    lo, hi = cd.GetArray(name).GetRange()
    assert 0.0 <= lo and hi <= 1.0 + 1e-12, (name, lo, hi)
print("ok   gas_final.xmf: %d cells; fluid_fraction %.3g..%.3g, pressure_pa %.4g..%.4g Pa" %
      ((nc,) + cd.GetArray("fluid_fraction").GetRange() + cd.GetArray("pressure_pa").GetRange()))
PY
pvpython --force-offscreen-rendering "$TMP/check.py" "$TMP/a" 2>&1 | grep -v "^$" ; rc=${PIPESTATUS[0]}
[ $rc -eq 0 ] || { echo "FAIL pvpython check (exit $rc)"; exit 1; }
/usr/bin/python3 - "$TMP/a" "$ROOT/experiments_data/parameter_sets/measured.toml" <<'PY' || { echo "FAIL HDF5 attributes"; exit 1; }
import sys, tomllib, h5py
d, set_path = sys.argv[1], sys.argv[2]
ref = tomllib.load(open(set_path, "rb"))
def text(v):
    return v.decode() if isinstance(v, bytes) else str(v)
want = {"particles_final.h5": {"position_m": "m", "velocity_m_s": "m/s", "angular_velocity_rad_s": "rad/s",
                               "radius_m": "m", "id": "1"},
        "gas_final.h5": {"fluid_fraction": "1", "pressure_pa": "Pa", "open_fraction": "1", "velocity_m_s": "m/s",
                         "time_s": "s"}}
for name, units in want.items():
    with h5py.File(d + "/" + name, "r") as f:
        got = tomllib.loads(text(f.attrs["parameter_set_toml"]))
        for pair in ("pp", "pw"):
            for k in ("restitution", "static_friction", "rolling_friction"):
                assert got[pair][k] == ref[pair][k], (name, pair, k, got[pair][k], ref[pair][k])
        assert text(f.attrs["parameter_set_path"]) == set_path, text(f.attrs["parameter_set_path"])
        groups = list(f.keys())
        assert groups, name
        n = 0
        for g in groups:
            for ds, u in units.items():
                assert text(f[g][ds].attrs["units"]) == u, (name, g, ds, f[g][ds].attrs.get("units"))
                n += 1
            for ds in f[g]:
                assert "units" in f[g][ds].attrs, (name, g, ds, "no units")
    print("ok   %s: units on %d datasets (%s), parameter set '%s' from %s" %
          (name, n, ", ".join("%s %s" % kv for kv in units.items()), got["name"], set_path))
PY
