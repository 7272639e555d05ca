#!/usr/bin/python3
"""Figures of one `demcal spout` run (called by the app after the run).

Usage: plot_spout.py OUT_DIR

Reads OUT_DIR/curve.csv, OUT_DIR/result.json, OUT_DIR/plane_solid_fraction.csv
and (optional) OUT_DIR/series.csv, writes
  OUT_DIR/curve.png                 characteristic curve dp(u), rising and
                                    falling branches, measured and simulated
                                    U_ms, dp_peak / dp_stable, plus the time
                                    series u(t), dp(t) in a second panel;
  OUT_DIR/solid_fraction_plane.png  time-averaged solid fraction on the central
                                    plane y = 0, one panel per velocity bin
                                    (at most MAX_PANELS, picked evenly).
Exit 0 on success; 1 (message on stderr) when an input file or column is
missing or unreadable; 3 when matplotlib/numpy are missing. No GUI (Agg).
"""
import csv
import json
import math
import os
import sys

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
except ImportError as e:  # pragma: no cover
    print(f"plot_spout.py: {e}; need matplotlib and numpy for /usr/bin/python3", file=sys.stderr)
    sys.exit(3)

MAX_PANELS = 12
PHI_MAX = 0.65
CURVE_COLUMNS = ("branch", "u_m_s", "dp_pa", "dp_sd_pa", "samples", "channel", "axis_solid_fraction_max")
PLANE_COLUMNS = ("branch", "u_m_s", "x_m", "z_m", "solid_fraction")
SERIES_COLUMNS = ("time_s", "u_m_s", "dp_pa")
BRANCH_ORDER = {"rising": 0, "point": 1, "falling": 2}


class InputProblem(Exception):
    pass


def fnum(text, where):
    try:
        return float(text)
    except (TypeError, ValueError):
        raise InputProblem(f"{where}: not a number: {text!r}")


def read_csv(path, required, optional=False):
    """Rows (dicts) of a CSV with '#' comment lines; checks the columns."""
    if not os.path.exists(path):
        if optional:
            return None
        raise InputProblem(f"missing file {path}")
    with open(path, newline="") as f:
        lines = [ln for ln in f if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise InputProblem(f"{path}: empty (no header line)")
    reader = csv.DictReader(lines)
    cols = [c.strip() for c in (reader.fieldnames or [])]
    missing = [c for c in required if c not in cols]
    if missing:
        raise InputProblem(f"{path}: missing column(s) {', '.join(missing)} (has: {', '.join(cols)})")
    rows = []
    for n, r in enumerate(reader, start=2):
        r = {(k or "").strip(): (v or "").strip() for k, v in r.items()}
        if any(r.get(c, "") == "" for c in required):
            raise InputProblem(f"{path}, data line {n}: empty field in {', '.join(required)}")
        rows.append(r)
    return rows


def read_json(path):
    if not os.path.exists(path):
        raise InputProblem(f"missing file {path}")
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError) as e:
        raise InputProblem(f"{path}: not readable JSON ({e})")


def finite(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def save(fig, path):
    tmp = path + ".tmp"
    fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    os.replace(tmp, path)


def load_curve(out_dir):
    path = os.path.join(out_dir, "curve.csv")
    rows = read_csv(path, CURVE_COLUMNS)
    curve = []
    for i, r in enumerate(rows):
        where = f"{path}, row {i + 1}"
        curve.append({
            "branch": r["branch"],
            "u": fnum(r["u_m_s"], where),
            "dp": fnum(r["dp_pa"], where),
            "sd": fnum(r["dp_sd_pa"], where),
            "samples": fnum(r["samples"], where),
            "channel": r["channel"] in ("1", "true", "True"),
            "axis_phi": fnum(r["axis_solid_fraction_max"], where),
        })
    if not curve:
        raise InputProblem(f"{path}: no curve points (header only)")
    return curve


def title_of(res):
    load = res.get("load_g", "?")
    t = f"Conical spouted bed, {load} g"
    if res.get("reduced_run"):
        cg = res.get("coarse_grain_ratio")
        cgs = f", coarse-grain ratio {cg:g}" if finite(cg) else ""
        t += f" \u2014 QUICK (reduced run, coarse-grained{cgs})"
    return t


def plot_curve(out_dir, res, curve, series):
    fig, (ax, axs) = plt.subplots(2, 1, figsize=(8.6, 8.4), gridspec_kw={"height_ratios": [3, 1.35]})
    styles = {
        "rising": dict(marker="o", ls="-", mfc="tab:blue", color="tab:blue", label="rising branch"),
        "falling": dict(marker="s", ls="--", mfc="white", color="tab:orange", label="falling branch"),
        "point": dict(marker="D", ls=":", mfc="tab:green", color="tab:green", label="fixed-velocity points"),
    }
    for br in sorted({c["branch"] for c in curve}, key=lambda b: BRANCH_ORDER.get(b, 9)):
        pts = sorted((c for c in curve if c["branch"] == br), key=lambda c: c["u"])
        st = dict(styles.get(br, dict(marker="^", ls="-.", mfc="gray", color="gray", label=br)))
        u = np.array([c["u"] for c in pts])
        dp = np.array([c["dp"] for c in pts])
        sd = np.array([c["sd"] if math.isfinite(c["sd"]) else 0.0 for c in pts])
        ax.errorbar(u, dp, yerr=sd, capsize=2.5, ms=5, lw=1.3, elinewidth=0.8, **st)
    measured = res.get("reference_measured_u_ms_m_s")
    if finite(measured):
        ax.axvline(measured, color="k", lw=1.6, label=f"measured U_ms {measured:.2f} m/s (reference paper)")
    ums = res.get("u_ms_m_s") or {}
    up, us = ums.get("pressure_falling_branch"), ums.get("solid_fraction_channel")
    if finite(up):
        ax.axvline(up, color="tab:red", lw=1.3, ls="-.", label=f"simulated U_ms {up:.2f} m/s (pressure, falling branch)")
    else:
        ax.plot([], [], " ", label="simulated U_ms (pressure): not found")
    if finite(us):
        ax.axvline(us, color="tab:purple", lw=1.3, ls=(0, (5, 2, 1, 2, 1, 2)),
                   label=f"simulated U_ms {us:.2f} m/s (solid-fraction channel)")
    else:
        ax.plot([], [], " ", label="simulated U_ms (solid fraction): not found")
    peak, stable = res.get("dp_peak_pa"), res.get("dp_stable_pa")
    if finite(peak):
        ax.axhline(peak, color="tab:blue", lw=1.0, ls=":", label=f"dp_peak {peak:.0f} Pa")
    if finite(stable):
        ax.axhline(stable, color="tab:orange", lw=1.0, ls=":", label=f"dp_stable {stable:.0f} Pa")
    ax.set_xlabel("inlet velocity at the Venturi entrance, u (m/s)")
    ax.set_ylabel("bed pressure drop, \u0394p (Pa)")
    ax.set_title(title_of(res), fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=7.5, loc="best", framealpha=0.85)

    if series:
        t = np.array([s[0] for s in series])
        su = np.array([s[1] for s in series])
        sdp = np.array([s[2] for s in series])
        l1 = axs.plot(t, su, color="tab:green", lw=1.0, label="u(t)")
        axs.set_ylabel("u (m/s)", color="tab:green")
        axs.set_xlabel("simulated time, t (s)")
        ax2 = axs.twinx()
        l2 = ax2.plot(t, sdp, color="tab:gray", lw=0.7, label="\u0394p(t)")
        ax2.set_ylabel("\u0394p (Pa)", color="tab:gray")
        # the first steps carry the start-up transient; keep the axis on the run
        if len(sdp) > 20:
            lo, hi = np.nanpercentile(sdp, [0.5, 99.5])
            pad = 0.1 * max(hi - lo, 1.0)
            ax2.set_ylim(min(0.0, lo - pad), hi + pad)
        axs.legend(l1 + l2, [x.get_label() for x in l1 + l2], fontsize=7.5, loc="upper right")
        axs.set_title("time series (series.csv)", fontsize=9)
        axs.grid(True, alpha=0.3)
    else:
        axs.text(0.5, 0.5, "series.csv missing or empty", ha="center", va="center", transform=axs.transAxes)
        axs.set_axis_off()
    fig.tight_layout()
    save(fig, os.path.join(out_dir, "curve.png"))


def pick_evenly(items, n):
    if n >= len(items):
        return list(items)
    if n <= 1:
        return [items[0]]
    idx = sorted({int(round(i * (len(items) - 1) / (n - 1))) for i in range(n)})
    return [items[i] for i in idx]


def plot_plane(out_dir, res, curve):
    path = os.path.join(out_dir, "plane_solid_fraction.csv")
    rows = read_csv(path, PLANE_COLUMNS)
    if not rows:
        raise InputProblem(f"{path}: no data rows")
    bins = {}
    for i, r in enumerate(rows):
        where = f"{path}, row {i + 1}"
        key = (r["branch"], r["u_m_s"])  # exact text of u identifies the bin
        bins.setdefault(key, []).append((fnum(r["x_m"], where), fnum(r["z_m"], where), fnum(r["solid_fraction"], where)))
    # chronological order: rising (ascending u), points, falling (descending u)
    by_branch = {}
    for key in bins:
        by_branch.setdefault(key[0], []).append(key)
    for br, keys in by_branch.items():
        keys.sort(key=lambda k: float(k[1]), reverse=(br == "falling"))
    branches = sorted(by_branch, key=lambda b: BRANCH_ORDER.get(b, 9))
    total = sum(len(by_branch[b]) for b in branches)
    quota = {}
    if total <= MAX_PANELS:
        quota = {b: len(by_branch[b]) for b in branches}
    else:
        # the falling branch (where U_ms is read) first, the rest shared by size
        for b in branches:
            quota[b] = max(1, int(math.floor(MAX_PANELS * len(by_branch[b]) / total)))
        while sum(quota.values()) < MAX_PANELS:
            grow = [b for b in branches if quota[b] < len(by_branch[b])]
            if not grow:
                break
            b = "falling" if "falling" in grow else max(grow, key=lambda x: len(by_branch[x]) - quota[x])
            quota[b] += 1
        while sum(quota.values()) > MAX_PANELS:
            b = max(branches, key=lambda x: quota[x])
            quota[b] -= 1
    chosen = []
    for b in branches:
        chosen += pick_evenly(by_branch[b], quota[b])

    # uniform grid of all cells that appear
    xs = np.unique(np.round([p[0] for k in chosen for p in bins[k]], 9))
    zs = np.unique(np.round([p[1] for k in chosen for p in bins[k]], 9))

    def edges(c):
        if len(c) == 1:
            return np.array([c[0] - 0.5e-3, c[0] + 0.5e-3])
        d = np.min(np.diff(c))
        return np.concatenate([c - 0.5 * d, [c[-1] + 0.5 * d]])

    xe, ze = edges(xs), edges(zs)
    xi = {v: i for i, v in enumerate(xs)}
    zi = {v: i for i, v in enumerate(zs)}
    # show the particle region (bed, spout, fountain) with a margin, not the
    # whole empty freeboard / inlet pipe
    zp = [p[1] for k in chosen for p in bins[k] if math.isfinite(p[2]) and p[2] > 0.01]
    dz = (ze[1] - ze[0]) if len(ze) > 1 else 1e-3
    z_lo = max(ze[0], min(zp) - 0.03) if zp else ze[0]
    z_hi = min(ze[-1], max(zp) + 0.04) if zp else ze[-1]
    if z_hi - z_lo < 4 * dz:
        z_lo, z_hi = ze[0], ze[-1]

    def channel_of(br, u):
        same = [c for c in curve if c["branch"] == br]
        if not same:
            return None
        c = min(same, key=lambda c: abs(c["u"] - u))
        return c["channel"] if abs(c["u"] - u) < 0.05 else None

    n = len(chosen)
    ncol = min(n, 6 if n > 8 else 4)
    nrow = int(math.ceil(n / ncol))
    width_m = xe[-1] - xe[0]
    height_m = z_hi - z_lo
    pw = 2.0
    ph = min(5.0, max(1.6, pw * height_m / max(width_m, 1e-9))) + 0.55
    fig, axes = plt.subplots(nrow, ncol, figsize=(max(pw * ncol + 1.4, 6.4), ph * nrow + 1.1), squeeze=False)
    mesh = None
    for a, key in zip(axes.flat, chosen):
        grid = np.full((len(zs), len(xs)), np.nan)
        for x, z, phi in bins[key]:
            grid[zi[round(z, 9)], xi[round(x, 9)]] = phi
        mesh = a.pcolormesh(xe * 100, ze * 100, np.ma.masked_invalid(grid), vmin=0.0, vmax=PHI_MAX,
                            cmap="viridis", shading="flat")
        a.set_ylim(z_lo * 100, z_hi * 100)
        a.set_aspect("equal")
        u = float(key[1])
        ch = channel_of(key[0], u)
        chs = "channel open" if ch else ("no channel" if ch is not None else "channel ?")
        a.set_title(f"{key[0]} u = {u:.2f} m/s\n{chs}", fontsize=8, color="tab:red" if ch else "black")
        a.tick_params(labelsize=6)
        a.set_xlabel("x (cm)", fontsize=7)
        a.set_ylabel("z (cm)", fontsize=7)
    for a in list(axes.flat)[n:]:
        a.set_axis_off()
    sup = title_of(res).replace(" \u2014 ", "\n") + "\ntime-averaged solid fraction on the central plane y = 0"
    if total > n:
        sup += f" ({n} of {total} velocity bins)"
    fig.suptitle(sup, fontsize=9)
    fig.tight_layout(rect=(0, 0, 0.86, 0.99))
    cax = fig.add_axes([0.88, 0.12, 0.02, 0.7])
    cb = fig.colorbar(mesh, cax=cax)
    cb.set_label("solid fraction (-)", fontsize=8)
    cb.ax.tick_params(labelsize=7)
    save(fig, os.path.join(out_dir, "solid_fraction_plane.png"))


def load_series(out_dir):
    path = os.path.join(out_dir, "series.csv")
    try:
        rows = read_csv(path, SERIES_COLUMNS, optional=True)
    except InputProblem as e:
        print(f"plot_spout.py: warning: {e}; no time-series panel", file=sys.stderr)
        return None
    if rows is None:
        print(f"plot_spout.py: warning: missing file {path}; no time-series panel", file=sys.stderr)
        return None
    out = []
    for i, r in enumerate(rows):
        try:
            out.append(tuple(fnum(r[c], f"{path}, row {i + 1}") for c in SERIES_COLUMNS))
        except InputProblem as e:
            print(f"plot_spout.py: warning: {e}; no time-series panel", file=sys.stderr)
            return None
    return out


def main(argv):
    if len(argv) != 2 or argv[1] in ("-h", "--help"):
        print(__doc__.strip(), file=sys.stderr)
        return 1
    out_dir = argv[1]
    if not os.path.isdir(out_dir):
        print(f"plot_spout.py: not a directory: {out_dir}", file=sys.stderr)
        return 1
    try:
        res = read_json(os.path.join(out_dir, "result.json"))
        if not isinstance(res, dict):
            raise InputProblem(f"{os.path.join(out_dir, 'result.json')}: not a JSON object")
        curve = load_curve(out_dir)
        series = load_series(out_dir)
        plot_curve(out_dir, res, curve, series)
        plot_plane(out_dir, res, curve)
    except InputProblem as e:
        print(f"plot_spout.py: {e}", file=sys.stderr)
        return 1
    print(f"plot_spout.py: wrote {os.path.join(out_dir, 'curve.png')} and "
          f"{os.path.join(out_dir, 'solid_fraction_plane.png')}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
