#!/usr/bin/python3
"""Assembles out/report.md from the JSON files of scripts/run_main_job.sh.

Usage:
  main_job_report.py [OUT]                 print the report (markdown) on stdout
  main_job_report.py --write-fitted-set OUT BASE.toml DEST.toml
      write DEST.toml: BASE.toml with the six coefficients (and their [std.*])
      replaced by the values of OUT/fit_{free_fall,inclined_plane,launch_ramp}.json;
      exit 1 (message on stderr) when a fit is missing or the result does not
      read back.
"""
import json
import math
import os
import re
import sys

TESTS = ("free_fall", "inclined_plane", "launch_ramp")
SPOUT = "spout_400g_quick"
NOTE_KEY = "main_job_fitted_set"
NOTE = ("the six contact coefficients and their [std.*] are the main job's fits (demcal fit); notes on them "
        "below, if any, describe the base set's values")


def load_from(out, name):
    path = os.path.join(out, name)
    if not os.path.exists(path):
        return None
    with open(path) as f:
        text = f.read().strip()
    if not text:
        return None
    try:
        return json.loads(text)
    except ValueError:
        return None


def finite(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


# ---------------------------------------------------------------- fitted set
def write_fitted_set(out, base_path, dest):
    fits = {}
    for t in TESTS:
        j = load_from(out, f"fit_{t}.json")
        if not j or not j.get("params"):
            print(f"main_job_report.py: no fit result {os.path.join(out, f'fit_{t}.json')}", file=sys.stderr)
            return 1
        fits[t] = j
    # (section, key) -> (value, source test)
    values = {}
    for t, j in fits.items():
        for pair, coeffs in j["params"].items():
            for k, v in coeffs.items():
                if not finite(v):
                    print(f"main_job_report.py: fit_{t}.json: {pair}.{k} is not finite", file=sys.stderr)
                    return 1
                values[(pair, k)] = (float(v), t)
                s = (j.get("std") or {}).get(pair, {}).get(k)
                if finite(s):
                    values[(f"std.{pair}", k)] = (float(s), t)
    with open(base_path) as f:
        lines = f.read().splitlines()
    base_name = None
    section = ""
    done = set()
    body = []
    noted = False
    header_done = False
    key_re = re.compile(r"^\s*([A-Za-z0-9_]+)\s*=")
    for ln in lines:
        if not header_done:
            if ln.strip() == "" or ln.lstrip().startswith("#"):
                continue  # the base file's leading comment block describes the base, not this set
            header_done = True
        m_sec = re.match(r"^\s*\[([^\]]+)\]\s*(#.*)?$", ln)
        if m_sec:
            section = m_sec.group(1).strip()
            body.append(ln)
            if section == "notes":
                body.append(f"{NOTE_KEY} = {json.dumps(NOTE)}")
                noted = True
            continue
        m = key_re.match(ln)
        if m:
            key = m.group(1)
            if section == "" and key == "name":
                mm = re.match(r'^\s*name\s*=\s*"([^"]*)"', ln)
                base_name = mm.group(1) if mm else "base"
                ln = None  # written below
            elif section == "" and key == "provenance":
                ln = None
            elif (section, key) in values:
                v, t = values[(section, key)]
                ln = f"{key} = {v!r}  # fitted: demcal fit --test {t}"
                done.add((section, key))
        if ln is not None:
            body.append(ln)
    if not noted:
        body += ["", "[notes]", f"{NOTE_KEY} = {json.dumps(NOTE)}"]
    missing = sorted(set(values) - done)
    std_missing = [m for m in missing if m[0].startswith("std.")]
    if std_missing:
        print(f"main_job_report.py: warning: {base_path} has no line for " +
              ", ".join(f"[{s}] {k}" for s, k in std_missing) + "; those standard errors are not written",
              file=sys.stderr)
        for m in std_missing:
            del values[m]
        missing = [m for m in missing if m not in std_missing]
    if missing:
        print(f"main_job_report.py: {base_path} has no line for " +
              ", ".join(f"[{s}] {k}" for s, k in missing), file=sys.stderr)
        return 1
    name = (base_name or "base") + "_fitted"
    srcs = ", ".join(f"{t} ({', '.join(sorted({k for (s, k), (_, tt) in values.items() if tt == t and not s.startswith('std')}))})"
                     for t in TESTS)
    prov = (f"fitted: demcal fit (scripts/run_main_job.sh) {srcs}, each fit with the base set {base_path} for the "
            f"coefficients it does not fit; [std.*] = the fits' standard errors; all other fields from the base set")
    head = [
        "# Parameter set written by scripts/main_job_report.py --write-fitted-set (main job):",
        f"# {base_path} with the six contact coefficients replaced by the main job's fits",
        "# (out/fit_*.json). Regenerated by every main job run; do not edit.",
        "",
        f"name = {json.dumps(name)}",
        f"provenance = {json.dumps(prov)}",
    ]
    text = "\n".join(head + body) + "\n"
    tmp = dest + ".tmp"
    with open(tmp, "w") as f:
        f.write(text)
    # read back
    try:
        import tomllib
        with open(tmp, "rb") as f:
            back = tomllib.load(f)
        for (s, k), (v, _) in values.items():
            node = back
            for part in s.split("."):
                node = node[part]
            if not math.isclose(node[k], v, rel_tol=0, abs_tol=0):
                raise ValueError(f"[{s}] {k} reads back as {node[k]!r}, not {v!r}")
    except ImportError:
        pass
    except (ValueError, KeyError, TypeError) as e:
        os.remove(tmp)
        print(f"main_job_report.py: the fitted set does not read back: {e}", file=sys.stderr)
        return 1
    os.replace(tmp, dest)
    print(f"wrote {dest} ('{name}'):")
    for (s, k), (v, t) in sorted(values.items()):
        print(f"  [{s}] {k} = {v:.6g}  (fit {t})")
    return 0


# ---------------------------------------------------------------- report
def pct(a, b):
    return 100.0 * (a - b) / b


def fmt(v, spec, none="not found"):
    return format(v, spec) if finite(v) else none


def pressure_caution(j):
    """A warning when the falling-branch dp rise of the pressure criterion is
    not sustained below U_ms (fluctuations rather than the bed collapsing)."""
    u_ms = (j.get("u_ms_m_s") or {}).get("pressure_falling_branch")
    stable = j.get("dp_stable_pa")
    jump = (j.get("criteria") or {}).get("dp_jump_fraction")
    if not (finite(u_ms) and finite(stable) and finite(jump)):
        return None
    thr = stable * (1 + jump)
    below = [c for c in j.get("curve") or [] if c.get("branch") == "falling" and finite(c.get("u_m_s"))
             and finite(c.get("dp_pa")) and c["u_m_s"] < u_ms]
    back = [c for c in below if c["dp_pa"] <= thr]
    if not below or not back:
        return None
    us = ", ".join(f"{c['u_m_s']:.1f}" for c in sorted(back, key=lambda c: -c["u_m_s"]))
    return (f"on the falling branch dp falls back to or below the threshold {thr:.0f} Pa "
            f"(stable level +{100 * jump:g} %) in {len(back)} of the {len(below)} bins below the pressure "
            f"criterion's U_ms (at {us} m/s): the crossing may be a fluctuation of dp rather than the collapse "
            f"of the spout, so the pressure-criterion U_ms of this run is weak evidence.")


def holds_section(out, j, status):
    """The short holds design of the main job (demcal spout --protocol holds --quick)."""
    measured = j.get("reference_measured_u_ms_m_s")
    params = j.get("parameter_set") or status.get("params") or "?"
    print(f"Parameter set: `{params}` ({status.get('params_kind', '?')}).\n")
    hold = j.get("hold") or {}
    design = j.get("design") or {}
    n = j.get("n_holds")
    text = (f"**A bracket, not an estimate with a 95 % interval.** This is the main job's SHORT holds design on the "
            f"QUICK reduced bed (coarse-grain ratio {fmt(j.get('coarse_grain_ratio'), 'g', '?')}): "
            f"{n} holds of the inlet velocity (the design's bracket, {fmt(design.get('u_high_m_s'), 'g', '?')} and "
            f"{fmt(design.get('u_low_m_s'), 'g', '?')} m/s, first), each settled "
            f"{fmt(hold.get('settle_s'), 'g', '?')} s and averaged over {hold.get('window_blocks', '?')} assumed "
            f"pulsation periods of {fmt(hold.get('pulsation_period_s'), 'g', '?')} s, "
            f"{fmt(j.get('simulated_time_s'), '.2f', '?')} s simulated. It tells whether each criterion sees "
            "spouting at the top and a collapsed bed at the bottom of the bracket, i.e. whether U_ms lies between "
            "them; the logistic fit through so few holds is not a measurement of U_ms (the full study: "
            "docs/spouted_bed.md section 9, some 12-40 holds).\n")
    print(text)
    print("| criterion | holds: spouting / not / undecided | U_ms inside the bracket? |")
    print("| --- | --- | --- |")
    rows = []
    csv_path = os.path.join(out, SPOUT, "holds.csv")
    if os.path.exists(csv_path):
        import csv
        with open(csv_path) as f:
            rows = list(csv.DictReader(f))
    for e in j.get("u_ms_estimates") or []:
        c = e.get("criterion")
        cls = [r.get(c) for r in rows]
        sp, no, und = cls.count("spouting"), cls.count("not_spouting"), cls.count("undecided")
        lo = [float(r["u_m_s"]) for r in rows if r.get(c) == "not_spouting"]
        hi = [float(r["u_m_s"]) for r in rows if r.get(c) == "spouting"]
        if lo and hi and max(lo) < min(hi):
            verdict = f"yes: between {max(lo):.1f} and {min(hi):.1f} m/s"
        elif hi and not lo:
            verdict = "no collapse seen: U_ms below the lowest hold (or undecided)"
        elif lo and not hi:
            verdict = "no spouting seen: U_ms above the highest hold"
        else:
            verdict = "not bracketed"
        print(f"| {c} | {sp} / {no} / {und} | {verdict} |")
    print()
    if finite(measured):
        print(f"- measured U_ms (reference paper): {measured:.2f} m/s")
    st = j.get("start") or {}
    if finite(st.get("dp_reference_pa")):
        print(f"- developed-spout pressure drop (start): {st['dp_reference_pa']:.0f} Pa")
    if finite(j.get("wall_time_s_this_run")):
        print(f"- wall time: {j['wall_time_s_this_run'] / 60:.1f} min")
    print(f"- holds: `{SPOUT}/holds.csv`; P(spouting) plot: `{SPOUT}/p_spouting.png`\n")


def spout_section(out, load):
    print("## Spouted bed (400 g, QUICK reduced bed)\n")
    status = load(f"{SPOUT}.status.json") or {}
    j = load(f"{SPOUT}.json")
    res_dir = os.path.join(out, SPOUT)
    if status.get("status") == "skipped":
        msg = f"Not run: skipped ({status.get('reason', 'DEMCAL_MAIN_JOB_SKIP_SPOUT=1')})."
        if os.path.exists(os.path.join(res_dir, "result.json")):
            msg += f" An earlier run's output in `{res_dir}/` is not reported here."
        print(msg + "\n")
        return
    if not j:
        # the command's stdout JSON is written only at the end of a successful run
        rc = status.get("rc")
        what = f"failed (exit {rc})" if status.get("status") == "failed" else "did not finish or did not run"
        print(f"**The QUICK spout run {what}**: no result in `{os.path.join(out, SPOUT + '.json')}`; "
              f"see `{os.path.join(out, SPOUT + '.log')}`.\n")
        return
    if j.get("protocol") == "holds":
        holds_section(out, j, status)
        return
    measured = j.get("reference_measured_u_ms_m_s")
    ums = j.get("u_ms_m_s") or {}
    cg = j.get("coarse_grain_ratio")
    ramp = j.get("ramp") or {}
    params = j.get("parameter_set") or status.get("params") or "?"
    kind = status.get("params_kind")
    if kind is None:
        kind = "fitted" if "fitted" in os.path.basename(str(params)) else "measured"
    if kind == "fitted":
        pnote = (f"`{params}`: the base measured set with the six coefficients fitted above "
                 "(`scripts/main_job_report.py --write-fitted-set`)")
    else:
        pnote = (f"`{params}`: the shipped **measured** set (placeholders for the reference paper's Table 4); "
                 "not the fitted set (`out/fitted_set.toml` was not written: see `out/fitted_set.log`, or the run was started by hand)")
    print(f"Parameter set: {pnote}.\n")
    ratio = f"{cg:g}" if finite(cg) else "?"
    n = j.get("n_particles")
    d = j.get("particle_diameter_m")
    if j.get("reduced_run"):
        text = (f"**Indicative only.** This is the QUICK reduced run (`demcal spout --quick`): coarse-grained parcels, "
                f"coarse-grain ratio {ratio}")
        if n is not None and finite(d):
            text += (f" ({n} parcels of {d * 1e3:.2f} mm instead of the reference paper's 29,399 particles "
                     f"of 2.93 mm)")
        text += ", fast velocity ramps"
        if all(finite(ramp.get(k)) for k in ("u_low_m_s", "u_high_m_s", "rate_m_s2", "bin_width_m_s")):
            text += (f" ({ramp['u_low_m_s']:g}-{ramp['u_high_m_s']:g}-{ramp['u_low_m_s']:g} m/s at "
                     f"{ramp['rate_m_s2']:g} m/s2, {ramp['bin_width_m_s']:g} m/s bins)")
        if finite(j.get("simulated_time_s")):
            text += f", {j['simulated_time_s']:.2f} s simulated"
        text += (". The bed has little time to settle into each regime and the parcels are larger than the "
                 "particles, so its U_ms is indicative only, not the full-scale prediction "
                 "(`demcal spout` without `--quick`).\n")
        print(text)
    else:
        print(f"Full-scale run (coarse-grain ratio {ratio}).\n")
    print("| criterion | simulated U_ms (m/s) | measured U_ms (m/s, reference paper) | deviation |")
    print("| --- | --- | --- | --- |")
    for key, label in (("pressure_falling_branch", "pressure drop, falling branch"),
                       ("solid_fraction_channel", "solid-fraction channel (central plane)")):
        v = ums.get(key)
        dev = f"{pct(v, measured):+.1f} %" if finite(v) and finite(measured) else "-"
        print(f"| {label} | {fmt(v, '.2f')} | {fmt(measured, '.2f', '?')} | {dev} |")
    v1 = j.get("u_ms_solid_fraction_first_closed_bin_m_s")
    if finite(v1) and v1 != ums.get("solid_fraction_channel"):
        dev = f"{pct(v1, measured):+.1f} %" if finite(measured) else "-"
        print(f"| solid-fraction channel, first closed bin (single-bin rule) | {fmt(v1, '.2f')} | "
              f"{fmt(measured, '.2f', '?')} | {dev} |")
    print()
    print(f"- dp_peak (rising branch): {fmt(j.get('dp_peak_pa'), '.0f', 'n/a')} Pa")
    print(f"- dp_stable (stable spouting, falling branch): {fmt(j.get('dp_stable_pa'), '.0f', 'n/a')} Pa")
    if finite(j.get("bed_weight_per_area_pa")):
        print(f"- bed weight per cone-bottom area (for scale): {j['bed_weight_per_area_pa']:.0f} Pa")
    if finite(j.get("wall_time_s")):
        print(f"- wall time: {j['wall_time_s'] / 60:.1f} min")
    if j.get("notes"):
        notes = re.sub(r"\d+\.\d{5,}", lambda m: f"{float(m.group(0)):.4g}", j["notes"].strip())
        print(f"- criteria notes: {notes}")
    print()
    caution = pressure_caution(j)
    if caution:
        print(f"Caution: {caution}\n")
    pngs = j.get("plot_png")
    # links relative to the report (written into OUT)
    if pngs:
        print(f"Characteristic curve: [{SPOUT}/curve.png]({SPOUT}/curve.png)\n")
        print(f"![characteristic curve, 400 g QUICK]({SPOUT}/curve.png)\n")
        print(f"Central-plane solid fraction per velocity bin: "
              f"[{SPOUT}/solid_fraction_plane.png]({SPOUT}/solid_fraction_plane.png)\n")
    else:
        note = j.get("plot_note") or "no figures"
        print(f"No figures: {note}. Data: [{SPOUT}/curve.csv]({SPOUT}/curve.csv).\n")


GOLF = "experiments_data/real/bounce_golf"


def golf_plot(out, j):
    """out/golf_residuals.png: standardized residual against bounce, one line per trial. None if no matplotlib."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except Exception as e:  # noqa: BLE001 - any import failure means no plot
        return None, f"no plot ({e})"
    rows = j.get("rows", [])
    trials = sorted({r.get("trial") for r in rows})
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    for t in trials:
        rr = [r for r in rows if r.get("trial") == t and finite(r.get("residual"))]
        ax[0].plot([r["bounce"] for r in rr], [1e3 * r["residual"] for r in rr], "o-", ms=3, lw=0.8)
        ax[1].plot([r["bounce"] for r in rr], [r["standardized_residual"] for r in rr], "o-", ms=3, lw=0.8)
    for r in j.get("outliers", []):
        ax[1].annotate(f"line {r['line']}", (r["bounce"], r["standardized_residual"]), fontsize=7)
    thr = j.get("outlier_threshold", 3.5)
    for a in ax:
        a.axhline(0, color="k", lw=0.5)
        a.set_xlabel("bounce n (interval from impact n to n+1)")
    ax[1].axhline(thr, color="r", lw=0.5, ls="--")
    ax[1].axhline(-thr, color="r", lw=0.5, ls="--")
    ax[0].set_ylabel("predicted - measured interval (ms)")
    ax[1].set_ylabel("standardized residual (robust scale)")
    fig.suptitle("golf ball bounce trains: residuals of the fitted restitution, one line per trial")
    fig.tight_layout()
    path = os.path.join(out, "golf_residuals.png")
    fig.savefig(path, dpi=110)
    return "golf_residuals.png", None


def golf_section(out, load):
    j = load("fit_golf.json")
    print("## Real data: golf-ball bounce trains (measured, acoustic timing)\n")
    if not j:
        print(f"Not run: no `{os.path.join(out, 'fit_golf.json')}`.\n")
        return
    print(f"Data: `{GOLF}` (measured; provenance and known defects in its README). "
          f"{j.get('n')} predicted intervals (bounces 2-8 of 20 drops; the first interval of each drop is "
          f"its initial state). Base set: `{j.get('base_params')}` (its contact law and stiffness).\n")
    if j.get("defaulted"):
        print("Defaulted conditions (not in the sidecar): " + "; ".join(j["defaulted"]) + ".\n")
    print("| fit | pw restitution | std | 95 % interval | rmse (ms) | outliers flagged |")
    print("| --- | --- | --- | --- | --- | --- |")
    def row(label, f):
        if not f:
            print(f"| {label} | not run | | | | |")
            return None
        e = f["params"]["pw"]["restitution"]
        sd = f["std"]["pw"]["restitution"]
        ci = f.get("ci95", {}).get("pw", {}).get("restitution", [None, None])
        print(f"| {label} | {e:.5f} | {fmt(sd, '.2g')} | [{fmt(ci[0], '.5f')}, {fmt(ci[1], '.5f')}] | "
              f"{1e3 * f['rmse']:.2f} | {len(f.get('outliers', []))} |")
        return e, sd
    a = row("least squares, all rows", j)
    h = row("Huber loss, all rows", load("fit_golf_huber.json"))
    w = load("fit_golf_without_slip.json")
    c = row(f"least squares, without line {w.get('dropped_line') if w else '?'}", w)
    print()
    if a and c:
        print(f"Removing the flagged line moves e by {c[0] - a[0]:+.2g} "
              f"({abs(c[0] - a[0]) / a[1]:.2f} standard errors of the all-rows fit).\n")
    ol = j.get("outliers", [])
    if ol:
        print(f"Rows flagged (|standardized residual| > {j.get('outlier_threshold')}, robust scale "
              f"{fmt(j.get('robust_scale'), '.3g')} relative):\n")
        print("| file line | trial | bounce | measured (s) | predicted (s) | standardized residual |")
        print("| --- | --- | --- | --- | --- | --- |")
        for r in ol:
            print(f"| {r['line']} | {r.get('trial')} | {r.get('bounce')} | {r['measured']:.6f} | "
                  f"{fmt(r.get('predicted'), '.6f')} | {fmt(r.get('standardized_residual'), '+.2f')} |")
        print()
    dg = load("diagnose_golf.json")
    if dg:
        print(f"Diagnosis (`demcal diagnose`): cause = **{dg.get('cause')}** ({dg.get('reason')}).\n")
        for f in dg.get("findings", []):
            print(f"- finding ({f.get('kind')}): {f.get('text')}")
        ex = dg.get("restitution_exponent")
        if ex:
            print(f"- free restitution exponent alpha = {fmt(ex.get('value'), '.3f')} +- {fmt(ex.get('std'), '.3f')}, "
                  f"95 % [{fmt(ex['ci95'][0], '.3f')}, {fmt(ex['ci95'][1], '.3f')}]; Kuwabara-Kono 1/5 inside: "
                  f"{ex.get('kuwabara_kono_0_2_inside')}")
        print()
    png, note = golf_plot(out, j)
    if png:
        print(f"![golf residuals]({png})\n")
    else:
        print(f"{note}; residuals per row in `fit_golf.json`.\n")


def report(out):
    def load(name):
        return load_from(out, name)

    print("# demcal main job report\n")
    print("Data: experiments_data/synthetic (synthetic, 3 % noise; see file headers).\n")
    print("## Fitted coefficients (Ceres, 95 % intervals from the covariance)\n")
    print("| test | pair | coefficient | value | std | rmse |")
    print("| --- | --- | --- | --- | --- | --- |")
    for t in TESTS:
        j = load(f"fit_{t}.json")
        if not j:
            print(f"| {t} | - | - | not run | | |")
            continue
        for pair, coeffs in j.get("params", {}).items():
            for k, v in coeffs.items():
                std = j.get("std", {}).get(pair, {}).get(k, float("nan"))
                std = std if finite(std) else float("nan")
                rmse = j.get("rmse")
                rmse = rmse if finite(rmse) else float("nan")
                print(f"| {t} | {pair} | {k} | {v:.5g} | {std:.2g} | {rmse:.3g} |")
    print()
    if os.path.exists(os.path.join(out, "fitted_set.toml")):
        print("All six fitted coefficients in one parameter set: `fitted_set.toml` "
              "(the set the spouted-bed step below is given).\n")
    c = load("compare.json")
    if c:
        print("## Parameter sets compared on the data\n")
        print("```")
        print(json.dumps(c.get("ranking", c), indent=1)[:3000])
        print("```\n")
    for t in TESTS:
        d = load(f"diagnose_{t}.json")
        if d:
            print(f"## Diagnosis, {t}: cause = {d.get('cause')}, discrepancy detected = {d.get('discrepancy_detected')}\n")
    golf_section(out, load)
    spout_section(out, load)


def main(argv):
    if len(argv) > 1 and argv[1] == "--write-fitted-set":
        if len(argv) != 5:
            print(__doc__.strip(), file=sys.stderr)
            return 1
        return write_fitted_set(argv[2], argv[3], argv[4])
    if len(argv) > 1 and argv[1] in ("-h", "--help"):
        print(__doc__.strip(), file=sys.stderr)
        return 0
    report(argv[1] if len(argv) > 1 else "out")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
