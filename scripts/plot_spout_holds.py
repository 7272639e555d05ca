#!/usr/bin/python3
"""P(spouting) against U of one `demcal spout --protocol holds` study (called
by the app after the study).

Usage: plot_spout_holds.py OUT_DIR

Reads OUT_DIR/holds.csv and OUT_DIR/result.json, writes OUT_DIR/p_spouting.png:
one panel per criterion (fountain, channel, pressure): each decided hold at 0
(not spouting) or 1 (spouting), undecided holds as grey crosses at 0.5, the
fitted logistic curve P(U) = 1 / (1 + exp(-(U - U_ms) / s)) with
s = width / (2 ln 9), the estimated U_ms and its 95 % interval, and the
reference paper's measured U_ms. Exit 0 on success; 1 (message on stderr)
when an input is missing or unreadable; 3 when matplotlib/numpy are missing.
No GUI (Agg).
"""
import csv
import json
import math
import sys

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
except ImportError as e:  # pragma: no cover
    print(f"plot_spout_holds.py: {e} (needs /usr/bin/python3 with matplotlib and numpy)", file=sys.stderr)
    sys.exit(3)


def main(d):
    try:
        res = json.load(open(d + "/result.json"))
        rows = list(csv.DictReader(open(d + "/holds.csv")))
    except (OSError, ValueError) as e:
        print(f"plot_spout_holds.py: {e}", file=sys.stderr)
        return 1
    est = {e["criterion"]: e for e in res["u_ms_estimates"]}
    measured = res.get("reference_measured_u_ms_m_s")
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6), sharey=True)
    us = [float(r["u_m_s"]) for r in rows] or [0.0]
    grid = np.linspace(min(us) - 1, max(us) + 1, 400)
    for ax, crit in zip(axes, ("fountain", "channel", "pressure")):
        for cls, y, style in (("spouting", 1.0, "o"), ("not_spouting", 0.0, "o"), ("undecided", 0.5, "x")):
            u = [float(r["u_m_s"]) for r in rows if r[crit] == cls]
            color = "tab:blue" if cls == "spouting" else "tab:red" if cls == "not_spouting" else "grey"
            ax.plot(u, [y] * len(u), style, color=color, alpha=0.6, label=f"{cls} ({len(u)})")
        e = est.get(crit, {})
        if e.get("u_ms_m_s") is not None:
            u50 = e["u_ms_m_s"]
            s = max(e["transition_width_m_s"] / (2 * math.log(9)), 1e-3)
            ax.plot(grid, 1 / (1 + np.exp(-(grid - u50) / s)), "k-", lw=1)
            lo, hi = e["ci95_m_s"]
            ax.axvspan(lo, hi, color="tab:green", alpha=0.2, label=f"95 % [{lo:.2f}, {hi:.2f}]")
            ax.axvline(u50, color="tab:green", lw=1.5, label=f"U_ms {u50:.2f} m/s")
            title = f"{crit}: U_ms {u50:.2f} m/s"
        else:
            title = f"{crit}: U_ms null"
            ax.text(0.02, 0.5, (e.get("reason") or "")[:60], transform=ax.transAxes, fontsize=7)
        if measured:
            ax.axvline(measured, color="k", ls="--", lw=1, label=f"measured {measured} m/s (paper)")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("inlet velocity U (m/s)")
        ax.legend(fontsize=6, loc="center right")
    axes[0].set_ylabel("P(spouting)")
    fig.suptitle(
        f"demcal spout --protocol holds: {res.get('load_g')} g, {len(rows)} holds"
        + (" (REDUCED: coarse-grained)" if res.get("reduced_run") else ""),
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(d + "/p_spouting.png", dpi=120)
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        sys.exit(1)
    sys.exit(main(sys.argv[1]))
