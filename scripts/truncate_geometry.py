#!/usr/bin/env python3
"""Writes a REDUCED spouted-bed vessel: the geometry file with the cone cut
at CONE_TOP_M above the screen and a cylindrical column of the cone's radius
there up to TOP_M. For cheap studies of the lighter loads (the 200 g bed is
6 cm deep; a 9 cm cone and a 16 cm top hold it and its fountain) on a
quarter of the gas cells. Not the reference vessel: label results reduced.

  scripts/truncate_geometry.py IN.toml CONE_TOP_M TOP_M > OUT.toml

The profile points below CONE_TOP_M, the Venturi and every other dimension
are kept; cone_top_z_m, the profile's last points, cone_height,
column_diameter and column_height are rewritten (the loader checks them
against the profile). Exit 2 with a message when the file does not have the
expected keys or the cut is not inside the cone.
"""
import math
import re
import sys


def fail(msg):
    sys.stderr.write(f"truncate_geometry.py: {msg}\n")
    sys.exit(2)


def main():
    if len(sys.argv) != 4:
        fail("usage: truncate_geometry.py IN.toml CONE_TOP_M TOP_M")
    path, cut, top = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
    text = open(path).read()

    def array(key):
        m = re.search(rf"^{key}\s*=\s*\[([^\]]*)\]", text, re.M)
        if not m:
            fail(f"{path}: no [profile] {key}")
        return m, [float(v) for v in m.group(1).split(",")]

    mz, z = array("z_m")
    mr, r = array("r_m")
    old_top = re.search(r"^cone_top_z_m\s*=\s*([0-9.eE+-]+)", text, re.M)
    if not old_top:
        fail(f"{path}: no cone_top_z_m")
    cone_top = float(old_top.group(1))
    bottom = [i for i, v in enumerate(z) if v >= 0][0]
    if not (z[bottom] < cut < cone_top and top > cut):
        fail(f"cut {cut} m must lie inside the cone (0, {cone_top}) m and below TOP_M {top} m")
    r_cut = r[bottom] + (r[bottom + 1] - r[bottom]) * (cut - z[bottom]) / (z[bottom + 1] - z[bottom])
    z2 = [v for v in z if v < cut - 1e-12] + [cut, top]
    r2 = r[:len(z2) - 2] + [r_cut, r_cut]
    fmt = lambda vs: ", ".join(f"{v:.6f}" for v in vs)
    # replace from the end so the match offsets stay valid
    for m, vals in sorted(((mz, z2), (mr, r2)), key=lambda p: -p[0].start()):
        text = text[:m.start(1)] + fmt(vals) + text[m.end(1):]
    text = re.sub(r"^cone_top_z_m\s*=\s*[0-9.eE+-]+", f"cone_top_z_m = {cut:.6f}", text, count=1, flags=re.M)
    for key, val in (("cone_height", cut), ("column_diameter", 2 * r_cut), ("column_height", top - cut)):
        text, n = re.subn(rf"(\[dimensions\.{key}\]\s*\nvalue\s*=\s*)[0-9.eE+-]+", rf"\g<1>{val:.6f}", text, count=1)
        if n != 1:
            fail(f"{path}: no [dimensions.{key}] value")
    text = re.sub(r'^name\s*=\s*"([^"]*)"', rf'name = "\1_truncated_{cut * 100:g}cm"', text, count=1, flags=re.M)
    sys.stdout.write(f"# REDUCED vessel written by scripts/truncate_geometry.py from {path}: cone cut at "
                     f"{cut} m, column of radius {r_cut:.6f} m to {top} m. Not the reference vessel.\n" + text)


if __name__ == "__main__":
    main()
