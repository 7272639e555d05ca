#!/usr/bin/env python3
"""Markdown table of `demcal spout` results side by side.

    /usr/bin/python3 scripts/spout_table.py out/spout_400g_quick out/spout_400g_quick_literature ...

Each argument is a spout output directory (its result.json). Columns: run,
load, parameter set (from the JSON written by the app, if present next to the
directory as <dir>.json), reduced or full, drag law, turbulence, U_ms by both
criteria with deviation from the measured value, dp_peak, dp_stable, and the
reference paper's own figures for the load (measured; its CFD-DEM with the
measured set; at 400 g also its CFD-DEM with the literature set).
"""
import json
import os
import sys

# Reference paper (abstract, section 4.2, conclusions): measured U_ms and its
# CFD-DEM predictions (measured set; literature set of Xiao et al. at 400 g).
PAPER = {400: (14.83, 14.7, 15.3), 300: (13.21, 12.3, None), 200: (11.83, 9.4, None)}


def fmt(v, nd=2):
    return "n/a" if v is None else f"{v:.{nd}f}"


def dev(v, ref):
    return "" if v is None else f" ({100 * (v - ref) / ref:+.1f} %)"


def main(dirs):
    if not dirs:
        print(__doc__, file=sys.stderr)
        return 1
    print("| run | load | set | mode | drag | turbulence | U_ms pressure (m/s) | U_ms solid fraction (m/s) "
          "| dp_peak (Pa) | dp_stable (Pa) | paper: measured / CFD-DEM (m/s) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for d in dirs:
        path = os.path.join(d, "result.json")
        try:
            r = json.load(open(path))
        except (OSError, ValueError) as e:
            print(f"spout_table: {path}: {e}", file=sys.stderr)
            return 1
        app = {}
        try:
            app = json.load(open(d.rstrip("/") + ".json"))
        except (OSError, ValueError):
            pass
        load = r["load_g"]
        meas, sim, lit = PAPER[load]
        up = r["u_ms_m_s"]["pressure_falling_branch"]
        us = r["u_ms_m_s"]["solid_fraction_channel"]
        mode = f"quick (cg {r['coarse_grain_ratio']:g})" if r["reduced_run"] else "full"
        pset = os.path.splitext(os.path.basename(app.get("parameter_set", "?")))[0]
        paper = f"{meas} / {sim}" + (f"; literature set {lit}" if lit else "")
        print(f"| {os.path.basename(d.rstrip('/'))} | {load} g | {pset} | {mode} | {r['drag_law']} | "
              f"{r['turbulence_model']} | {fmt(up)}{dev(up, meas)} | {fmt(us)}{dev(us, meas)} | "
              f"{fmt(r['dp_peak_pa'], 0)} | {fmt(r['dp_stable_pa'], 0)} | {paper} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
