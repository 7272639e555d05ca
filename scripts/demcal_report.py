#!/usr/bin/python3
"""One self-contained HTML page from a demcal main-job or study folder
(`demcal report DIR` runs this script).

Usage: demcal_report.py DIR [--out FILE] [--title TEXT] [--json]

Looks in DIR and up to two folders below it for
  - fit results: JSON objects printed by `demcal fit --json` (keys test,
    params, std, rows): coefficient table with 95 % intervals, measured
    against predicted, standardized residuals, the rows flagged as outliers;
  - diagnoses: `demcal diagnose --json` output (keys baseline, cause,
    discrepancy_detected) and the residuals.csv it names (or a residuals.csv
    in a folder diagnose_<test>/ beside it): the named cause and its gain,
    the candidates, the residuals against each covariate before and after
    the model extension;
  - set comparisons: `demcal compare --json` (keys ranking, sets);
  - spout runs (`demcal spout`, ramp or points protocol): a folder with
    result.json and curve.csv: the characteristic curve with the measured
    U_ms marked, the central-plane solid fraction per velocity bin
    (plane_solid_fraction.csv), drawn by scripts/plot_spout.py;
  - bed diagnoses (`demcal diagnose-bed --out FILE.json`): the deviation of
    U_ms from the measured value per study with its interval, the candidates'
    verdicts and the conclusion per scale;
  - spout holds studies (`demcal spout --protocol holds`): a folder with
    result.json (u_ms_estimates) and holds.csv: U_ms with its interval per
    criterion and P(spouting) against U, drawn by scripts/plot_spout_holds.py;
  - sensitivity studies (`demcal sensitivity`): sensitivity.json: the OAT
    swings (tornado chart) and Morris mu* and sigma;
  - the main job's spout status (spout_400g_quick.status.json).
A section appears only when its inputs exist. Figures are PNGs drawn here
with matplotlib (Debian python3-matplotlib) and embedded as base64 data
URIs: the page needs no other file and no network.

Writes DIR/report.html (or --out) atomically (temporary name, fsync, rename).
Exit 0 written; 2 bad input (DIR not a folder, none of the inputs found: the
message names what was looked for; an input that does not parse is named
and skipped, not fatal); 3 matplotlib or numpy missing.
"""
import base64
import csv
import datetime
import html
import io
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
except ImportError as e:  # pragma: no cover
    print(f"demcal report: {e} (needs /usr/bin/python3 with matplotlib and numpy: Debian python3-matplotlib)",
          file=sys.stderr)
    sys.exit(3)

HERE = os.path.dirname(os.path.abspath(__file__))
MAX_DEPTH = 2
LOOKED_FOR = ("fit results (JSON of `demcal fit --json`: keys test, params, std, rows), "
              "diagnoses (`demcal diagnose --json`: keys baseline, cause, discrepancy_detected), "
              "set comparisons (`demcal compare --json`: keys ranking, sets), "
              "spout runs (a folder with result.json and curve.csv), "
              "spout holds studies (a folder with result.json and holds.csv), "
              "sensitivity studies (sensitivity.json), "
              "bed diagnoses (`demcal diagnose-bed --out`: keys deviations, verdicts, conclusions)")
TEST_LABEL = {"free_fall": "free-fall drop (restitution)", "inclined_plane": "inclined plane (static friction)",
              "launch_ramp": "launch ramp (rolling friction)"}
OBSERVABLE = {"free_fall": "rebound height or bounce interval", "inclined_plane": "slide angle",
              "launch_ramp": "rolling distance"}
PAIR_COLOR = {"pp": "tab:blue", "pw": "tab:orange"}


def finite(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def fmt(v, spec=".4g", none="-"):
    return format(v, spec) if finite(v) else none


def esc(s):
    return html.escape(str(s), quote=True)


def tidy(text):
    """Library messages print some numbers with all their digits: 4 significant ones are enough to read."""
    return re.sub(r"-?\d+\.\d{5,}", lambda m: f"{float(m.group(0)):.4g}", str(text or ""))


class Page:
    def __init__(self, title):
        self.title = title
        self.parts = []
        self.toc = []
        self.figures = 0
        self.sections = []
        self.warnings = []

    def h2(self, text, key):
        anchor = f"s{len(self.toc) + 1}"
        self.toc.append((anchor, text))
        self.sections.append(key)
        self.parts.append(f'<h2 id="{anchor}">{esc(text)}</h2>')

    def h3(self, text):
        self.parts.append(f"<h3>{esc(text)}</h3>")

    def p(self, text, raw=False, cls=None):
        c = f' class="{cls}"' if cls else ""
        self.parts.append(f"<p{c}>{text if raw else esc(text)}</p>")

    def ul(self, items):
        if items:
            self.parts.append("<ul>" + "".join(f"<li>{esc(i)}</li>" for i in items) + "</ul>")

    def table(self, header, rows, cls=None):
        c = f' class="{cls}"' if cls else ""
        out = [f"<table{c}><thead><tr>" + "".join(f"<th>{esc(h)}</th>" for h in header) + "</tr></thead><tbody>"]
        for r in rows:
            out.append("<tr>" + "".join(f"<td>{esc(x)}</td>" for x in r) + "</tr>")
        out.append("</tbody></table>")
        self.parts.append("".join(out))

    def png(self, data, alt, caption=None):
        b64 = base64.b64encode(data).decode("ascii")
        self.figures += 1
        cap = f"<figcaption>{esc(caption)}</figcaption>" if caption else ""
        self.parts.append(f'<figure><img src="data:image/png;base64,{b64}" alt="{esc(alt)}">{cap}</figure>')

    def fig(self, fig, alt, caption=None):
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=100)
        plt.close(fig)
        self.png(buf.getvalue(), alt, caption)

    def warn(self, text):
        self.warnings.append(text)

    def html(self, source):
        now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
        toc = "".join(f'<li><a href="#{a}">{esc(t)}</a></li>' for a, t in self.toc)
        warn = ""
        if self.warnings:
            warn = ('<div class="warn"><b>Inputs skipped:</b><ul>' +
                    "".join(f"<li>{esc(w)}</li>" for w in self.warnings) + "</ul></div>")
        return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{esc(self.title)}</title>
<style>
body {{ font-family: sans-serif; max-width: 1100px; margin: 1.5em auto; padding: 0 1em; color: #222; line-height: 1.4; }}
h1 {{ font-size: 1.6em; }} h2 {{ border-bottom: 1px solid #bbb; margin-top: 2em; }} h3 {{ margin-top: 1.4em; }}
table {{ border-collapse: collapse; margin: 0.6em 0; font-size: 0.9em; }}
th, td {{ border: 1px solid #ccc; padding: 0.2em 0.5em; text-align: left; }}
th {{ background: #f0f0f0; }}
figure {{ margin: 0.8em 0; }} img {{ max-width: 100%; height: auto; border: 1px solid #eee; }}
figcaption {{ font-size: 0.85em; color: #555; }}
.warn {{ background: #fff4e0; border: 1px solid #e0b060; padding: 0.4em 0.8em; }}
.note {{ color: #555; font-size: 0.9em; }}
.cause {{ font-size: 1.1em; }}
</style></head><body>
<h1>{esc(self.title)}</h1>
<p class="note">Written by <code>demcal report</code> from <code>{esc(source)}</code>, {now}.
Every figure is drawn from the files named in its section (matplotlib); the page needs no other file.</p>
{warn}
<nav><ul>{toc}</ul></nav>
{chr(10).join(self.parts)}
</body></html>
"""


# ---------------------------------------------------------------- discovery
def walk(root):
    """(folder, files) for root and folders up to MAX_DEPTH below it, sorted, hidden ones left out."""
    out = []

    def rec(d, depth):
        try:
            names = sorted(os.listdir(d))
        except OSError:
            return
        files = [n for n in names if not n.startswith(".") and os.path.isfile(os.path.join(d, n))]
        out.append((d, files))
        if depth < MAX_DEPTH:
            for n in names:
                p = os.path.join(d, n)
                if not n.startswith(".") and os.path.isdir(p) and not os.path.islink(p):
                    rec(p, depth + 1)

    rec(root, 0)
    return out


def load_json(path, page):
    try:
        with open(path) as f:
            text = f.read()
        if not text.strip():
            return None
        return json.loads(text)
    except (OSError, ValueError) as e:
        page.warn(f"{path}: not JSON ({e})")
        return None


def rel(path, root):
    r = os.path.relpath(path, root)
    return path if r.startswith("..") else r


def discover(root, page):
    found = {"fits": [], "diagnoses": [], "compares": [], "spouts": [], "holds": [], "sensitivity": [],
             "bed_diagnoses": [], "status": []}
    for d, files in walk(root):
        fs = set(files)
        if "result.json" in fs and "holds.csv" in fs:
            j = load_json(os.path.join(d, "result.json"), page)
            if isinstance(j, dict) and "u_ms_estimates" in j:
                found["holds"].append((d, j))
        elif "result.json" in fs and "curve.csv" in fs:
            j = load_json(os.path.join(d, "result.json"), page)
            if isinstance(j, dict):
                found["spouts"].append((d, j))
        if "sensitivity.json" in fs:
            j = load_json(os.path.join(d, "sensitivity.json"), page)
            if isinstance(j, dict) and "factors" in j:
                found["sensitivity"].append((d, j))
        for n in files:
            if not n.endswith(".json") or n in ("result.json", "sensitivity.json", "study.json", "start.json",
                                                  "timings.json", "bed_fill.json"):
                continue
            p = os.path.join(d, n)
            if n.endswith(".status.json"):
                j = load_json(p, page)
                if isinstance(j, dict) and "status" in j:
                    found["status"].append((p, j))
                continue
            # a spout run's stdout JSON duplicates its folder's result.json; the per-hold and per-point files are parts
            if os.path.basename(d) in ("holds", "points") or n.startswith("spout_checkpoint"):
                continue
            j = load_json(p, page)
            if not isinstance(j, dict):
                continue
            if "deviations" in j and "verdicts" in j and "conclusions" in j:
                found["bed_diagnoses"].append((p, j))
            elif "baseline" in j and "cause" in j and "discrepancy_detected" in j:
                found["diagnoses"].append((p, j))
            elif "params" in j and "std" in j and "rows" in j and "test" in j:
                found["fits"].append((p, j))
            elif "ranking" in j and "sets" in j:
                found["compares"].append((p, j))
    return found


# ---------------------------------------------------------------- fits
def fit_rows_table(page, fits, root):
    rows = []
    for p, j in fits:
        for pair, coeffs in (j.get("params") or {}).items():
            for k, v in coeffs.items():
                sd = ((j.get("std") or {}).get(pair) or {}).get(k)
                ci = ((j.get("ci95") or {}).get(pair) or {}).get(k) or [None, None]
                bci = ((j.get("bootstrap_ci95") or {}).get(pair) or {}).get(k)
                rows.append([rel(p, root), j.get("test"), pair, k, fmt(v, ".5g"), fmt(sd, ".2g"),
                             f"[{fmt(ci[0], '.5g')}, {fmt(ci[1], '.5g')}]",
                             f"[{fmt(bci[0], '.5g')}, {fmt(bci[1], '.5g')}]" if bci else "-",
                             f"{fmt(j.get('rmse'), '.3g')} {j.get('unit', '')}", j.get("n"),
                             (j.get("loss") or {}).get("name", "-"), len(j.get("outliers") or [])])
    page.table(["file", "test", "pair", "coefficient", "value", "std", "95 % interval (covariance)",
                "95 % interval (bootstrap)", "rmse", "rows", "loss", "outliers"], rows)


def fit_figure(page, p, j, root):
    rows = [r for r in j.get("rows") or [] if finite(r.get("measured")) and finite(r.get("predicted"))]
    if not rows:
        page.p(f"{rel(p, root)}: no rows with a prediction; no figure.", cls="note")
        return
    unit = j.get("unit", "")
    fig, (ax, axr, axc) = plt.subplots(1, 3, figsize=(13, 3.9), gridspec_kw={"width_ratios": [1.1, 1.3, 0.9]})
    pairs = sorted({r["pair"] for r in rows})
    for pair in pairs:
        rr = [r for r in rows if r["pair"] == pair]
        ax.scatter([r["measured"] for r in rr], [r["predicted"] for r in rr], s=12, color=PAIR_COLOR.get(pair),
                   label=pair)
        sr = [r for r in rr if finite(r.get("standardized_residual"))]
        axr.scatter([r["row"] for r in sr], [r["standardized_residual"] for r in sr], s=12,
                    color=PAIR_COLOR.get(pair), label=pair)
    lo = min(min(r["measured"] for r in rows), min(r["predicted"] for r in rows))
    hi = max(max(r["measured"] for r in rows), max(r["predicted"] for r in rows))
    ax.plot([lo, hi], [lo, hi], "k-", lw=0.7, label="predicted = measured")
    ax.set_xlabel(f"measured ({unit})")
    ax.set_ylabel(f"predicted at the fit ({unit})")
    ax.legend(fontsize=7)
    thr = j.get("outlier_threshold")
    if finite(thr):
        for s in (thr, -thr):
            axr.axhline(s, color="r", lw=0.6, ls="--")
    axr.axhline(0, color="k", lw=0.5)
    for o in j.get("outliers") or []:
        if finite(o.get("standardized_residual")):
            axr.scatter([o["row"]], [o["standardized_residual"]], s=60, facecolors="none", edgecolors="r")
            axr.annotate(f"line {o.get('line')}", (o["row"], o["standardized_residual"]), fontsize=7,
                         xytext=(3, 3), textcoords="offset points")
    axr.set_xlabel("data row")
    axr.set_ylabel("standardized residual (robust scale)")
    # coefficient values with their 95 % intervals
    labels, vals, los, his, blo = [], [], [], [], []
    for pair, coeffs in (j.get("params") or {}).items():
        for k, v in coeffs.items():
            ci = ((j.get("ci95") or {}).get(pair) or {}).get(k) or [None, None]
            b = ((j.get("bootstrap_ci95") or {}).get(pair) or {}).get(k)
            labels.append(f"{pair}.{k}")
            vals.append(v)
            los.append(v - ci[0] if finite(ci[0]) else 0)
            his.append(ci[1] - v if finite(ci[1]) else 0)
            blo.append(b if b and finite(b[0]) and finite(b[1]) else None)
    y = np.arange(len(labels))
    axc.errorbar(vals, y, xerr=[los, his], fmt="o", color="k", capsize=4, label="95 % (covariance)")
    for i, b in enumerate(blo):
        if b:
            axc.plot(b, [i + 0.15, i + 0.15], color="tab:green", lw=2, label="95 % (bootstrap)" if i == 0 else None)
    axc.set_yticks(y)
    axc.set_yticklabels(labels, fontsize=8)
    axc.set_ylim(-0.7, len(labels) - 0.3)
    axc.set_xlabel("fitted value")
    axc.legend(fontsize=7)
    fig.suptitle(f"{TEST_LABEL.get(j.get('test'), j.get('test'))}: {rel(p, root)}", fontsize=9)
    fig.tight_layout()
    page.fig(fig, f"fit {j.get('test')}",
             f"Left: measured {OBSERVABLE.get(j.get('test'), 'observable')} against the prediction at the fitted "
             f"coefficients, one point per data row. Middle: standardized residuals, the outlier threshold "
             f"(+-{fmt(thr, 'g')}) dashed, flagged rows circled with their file line. Right: fitted coefficients "
             f"with 95 % intervals.")


def fits_section(page, fits, root):
    page.h2("Fitted coefficients, data and intervals", "fits")
    page.p("Fits of the bench-test coefficients (`demcal fit`): value, standard error and 95 % interval from the "
           "covariance (and the bootstrap percentile interval where it was run).")
    fit_rows_table(page, fits, root)
    for p, j in fits:
        page.h3(f"{TEST_LABEL.get(j.get('test'), j.get('test'))}: {rel(p, root)}")
        bits = [f"model {j.get('model')}", f"optimizer {j.get('optimizer')}", f"base set {j.get('base_params')}",
                f"{j.get('n')} rows", f"{j.get('simulations')} simulations ({j.get('failed_simulations')} failed)"]
        page.p("; ".join(str(b) for b in bits) + ".", cls="note")
        if j.get("defaulted"):
            page.p("Defaulted conditions (not in the data's sidecar): " + "; ".join(j["defaulted"]) + ".", cls="note")
        fit_figure(page, p, j, root)


def outliers_section(page, fits, root):
    flagged = [(p, j) for p, j in fits if j.get("outliers")]
    page.h2("Outliers (flagged rows)", "outliers")
    if not flagged:
        page.p(f"No row flagged in {len(fits)} fit(s) (|standardized residual| above the threshold, robust scale).")
        return
    for p, j in flagged:
        page.h3(f"{rel(p, root)}: {len(j['outliers'])} of {j.get('n')} rows flagged "
                f"(|standardized residual| > {fmt(j.get('outlier_threshold'), 'g')}, "
                f"robust scale {fmt(j.get('robust_scale'), '.3g')})")
        page.table(["file line", "row", "pair", "trial", "bounce", "measured", "predicted", "standardized residual"],
                   [[o.get("line"), o.get("row"), o.get("pair"), o.get("trial", "-"), o.get("bounce", "-"),
                     fmt(o.get("measured"), ".6g"), fmt(o.get("predicted"), ".6g"),
                     fmt(o.get("standardized_residual"), "+.2f")] for o in j["outliers"]])
    page.p("A flagged row is not removed: check it in the lab notes and refit without it if it is a mistake.",
           cls="note")


# ---------------------------------------------------------------- diagnosis
def residual_csv_for(p, j, root):
    cands = []
    if j.get("residuals_csv"):
        r = j["residuals_csv"]
        cands += [r, os.path.join(os.path.dirname(p), r), os.path.join(root, r)]
        # the command's --out-dir relative to where it ran: try its last two parts below the JSON's folder and root
        parts = os.path.normpath(r).split(os.sep)
        if len(parts) >= 2:
            cands += [os.path.join(os.path.dirname(p), *parts[-2:]), os.path.join(root, *parts[-2:])]
    stem = os.path.splitext(os.path.basename(p))[0]
    cands += [os.path.join(os.path.dirname(p), stem, "residuals.csv"),
              os.path.join(os.path.dirname(p), f"diagnose_{j.get('test')}", "residuals.csv")]
    for c in cands:
        if os.path.isfile(c):
            return c
    return None


def residual_figure(page, path, j):
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        page.warn(f"{path}: {e}")
        return
    if not rows:
        return
    fixed = {"row", "pair", "measured", "baseline_predicted", "baseline_relative_residual", "extended_predicted",
             "extended_relative_residual"}
    covs = [c for c in rows[0].keys() if c not in fixed]
    if not covs:
        covs = ["row"]

    def num(s):
        try:
            return float(s)
        except (TypeError, ValueError):
            return float("nan")

    has_ext = any(r.get("extended_relative_residual") not in ("", None) for r in rows)
    fig, axes = plt.subplots(1, len(covs), figsize=(max(4.2 * len(covs), 6), 3.5), squeeze=False)
    for ax, c in zip(axes[0], covs):
        x = [num(r[c]) for r in rows]
        ax.scatter(x, [100 * num(r["baseline_relative_residual"]) for r in rows], s=12, color="tab:red",
                   label=f"before: {(j.get('baseline') or {}).get('model', 'baseline')}")
        if has_ext:
            ax.scatter(x, [100 * num(r["extended_relative_residual"]) for r in rows], s=12, color="tab:blue",
                       marker="^", label=f"after: {(j.get('extended') or {}).get('model', 'extended')}")
        ax.axhline(0, color="k", lw=0.6)
        ax.set_xlabel(c)
        ax.set_ylabel("relative residual (%)")
        ax.legend(fontsize=7)
    fig.suptitle(f"{j.get('test')}: residuals before and after the model extension (cause: {j.get('cause')})",
                 fontsize=9)
    fig.tight_layout()
    page.fig(fig, f"residuals {j.get('test')}",
             f"Relative residuals (predicted - measured) / measured against each covariate, from {path}: "
             + ("baseline (red) and extended model (blue)." if has_ext else "baseline only (no extension named)."))


def diagnosis_section(page, diags, root):
    page.h2("Diagnosis: named causes and gains", "diagnosis")
    page.p("What the baseline bench-test model gets wrong (`demcal diagnose`): the structure of its residuals, the "
           "cause named from the mechanism catalog, and the gain of the extended model on held-out data "
           "(docs/diagnosis.md).")
    summary = []
    for p, j in diags:
        g = j.get("gain") or {}
        summary.append([rel(p, root), j.get("test"), j.get("n"), j.get("discrepancy_detected"), j.get("cause"),
                        ", ".join(j.get("ambiguous_with") or []) or "-", fmt(g.get("rmse_ratio"), ".3f"),
                        fmt(g.get("delta_bic"), ".1f"), fmt(g.get("heldout_rmse_ratio"), ".3f")])
    page.table(["file", "test", "rows", "discrepancy detected", "cause", "ambiguous with", "rmse ratio",
                "delta BIC", "held-out rmse ratio"], summary)
    for p, j in diags:
        page.h3(f"{TEST_LABEL.get(j.get('test'), j.get('test'))}: cause {j.get('cause')}")
        page.p(f"<b>Cause: {esc(j.get('cause'))}</b>. {esc(tidy(j.get('reason', '')))}", raw=True, cls="cause")
        if j.get("data"):
            page.p(f"Data: {j['data']}; base set {j.get('params')}.", cls="note")
        models = []
        for label, m in (("baseline (before)", j.get("baseline")), ("extended (after)", j.get("extended"))):
            if not m:
                continue
            coeffs = "; ".join(f"{pair}.{k} = {fmt(v, '.4g')}" for pair, cc in (m.get("params") or {}).items()
                               if pair != "mechanisms" for k, v in cc.items())
            mech = "; ".join(f"{k} = {fmt(v, '.4g')}" for k, v in ((m.get("params") or {}).get("mechanisms") or {}).items())
            models.append([label, m.get("model"), coeffs, mech or "-", fmt(m.get("rmse"), ".4g"),
                           fmt(m.get("bic"), ".1f"), fmt(m.get("heldout_relative_rmse"), ".4g"),
                           (m.get("residual_structure") or {}).get("structured")])
        page.table(["model", "name", "coefficients", "mechanism parameters", "rmse", "BIC",
                    "held-out relative rmse", "residuals structured"], models)
        dc = j.get("dem_check")
        if dc:
            page.p(f"Full-DEM check at the fitted values: baseline rmse {fmt(dc.get('baseline_rmse'), '.4g')}"
                   + (f", extended rmse {fmt(dc.get('extended_rmse'), '.4g')}" if "extended_rmse" in dc else "") + ".",
                   cls="note")
        cands = j.get("candidates") or []
        if cands:
            page.table(["candidate mechanism", "delta BIC", "held-out rmse", "removes structure", "pinned at bound"],
                       [[c.get("mechanism"), fmt(c.get("delta_bic"), ".1f"), fmt(c.get("heldout_rmse"), ".4g"),
                         c.get("removes_structure"), ", ".join(c.get("pinned_at_bound") or []) or "-"]
                        for c in cands])
        if j.get("next_experiment"):
            page.p(f"Not decisive between {', '.join(j.get('ambiguous_with') or [])}; next experiment: "
                   f"{j['next_experiment']}")
        page.ul([f"finding ({f.get('kind')}): {tidy(f.get('text'))}" for f in j.get("findings") or []])
        ex = j.get("restitution_exponent")
        if ex:
            ci = ex.get("ci95") or [None, None]
            page.p(f"Free restitution exponent alpha = {fmt(ex.get('value'), '.3f')} +- {fmt(ex.get('std'), '.3f')}, "
                   f"95 % [{fmt(ci[0], '.3f')}, {fmt(ci[1], '.3f')}]; Kuwabara-Kono 1/5 inside: "
                   f"{ex.get('kuwabara_kono_0_2_inside')}.")
        csvp = residual_csv_for(p, j, root)
        if csvp:
            residual_figure(page, csvp, j)
        else:
            page.p(f"No residuals.csv found for {rel(p, root)} (looked for the JSON's residuals_csv and "
                   f"diagnose_{j.get('test')}/residuals.csv beside it).", cls="note")


# ---------------------------------------------------------------- compare
def compare_section(page, comps, root):
    page.h2("Parameter sets compared on the data", "compare")
    for p, j in comps:
        page.p(f"{rel(p, root)}: data {j.get('data')}; score = {j.get('score')}; ranking: "
               + " > ".join(j.get("ranking") or []) + ".")
        tests = j.get("tests") or []
        sets = j.get("sets") or []
        rows = []
        for s in sets:
            r = [s.get("name"), s.get("rank"), fmt(100 * s["score"], ".2f") + " %" if finite(s.get("score")) else "-"]
            for t in tests:
                c = (s.get("tests") or {}).get(t) or {}
                r.append(f"{fmt(c.get('rmse'), '.3g')} / {fmt(c.get('bias'), '+.3g')} / "
                         f"{fmt(100 * c['relative_rmse'], '.1f') if finite(c.get('relative_rmse')) else '-'} %")
            rows.append(r)
        page.table(["set", "rank", "score"] + [f"{t}: rmse / bias / relative rmse" for t in tests], rows)
        if sets and tests:
            fig, ax = plt.subplots(figsize=(max(5.0, 2.5 + 2.2 * len(tests)), 3.4))
            w = min(0.8 / len(sets), 0.3)
            for k, s in enumerate(sets):
                vals = [100 * ((s.get("tests") or {}).get(t) or {}).get("relative_rmse", float("nan"))
                        if finite(((s.get("tests") or {}).get(t) or {}).get("relative_rmse")) else 0 for t in tests]
                ax.bar(np.arange(len(tests)) + (k - (len(sets) - 1) / 2) * w, vals, w, label=f"{s.get('name')} "
                       f"(rank {s.get('rank')})")
            ax.set_xticks(np.arange(len(tests)))
            ax.set_xticklabels(tests)
            ax.set_ylabel("relative rmse of the predictions (%)")
            ax.legend(fontsize=8)
            fig.tight_layout()
            page.fig(fig, "set comparison", "Relative RMSE of each set's predictions on each test's data "
                     "(lower is better; the score is their root mean square).")


# ---------------------------------------------------------------- spouted bed
def run_plot_script(script, files, src):
    """Copies `files` of src into a temporary folder, runs scripts/<script> on it, returns {png name: bytes}."""
    tmp = tempfile.mkdtemp(prefix="demcal_report_")
    try:
        for n in files:
            if os.path.isfile(os.path.join(src, n)):
                shutil.copy(os.path.join(src, n), tmp)
        r = subprocess.run([sys.executable, os.path.join(HERE, script), tmp], capture_output=True, text=True,
                           timeout=300)
        out = {}
        for n in sorted(os.listdir(tmp)):
            if n.endswith(".png"):
                with open(os.path.join(tmp, n), "rb") as f:
                    out[n] = f.read()
        return out, (r.stderr.strip().splitlines() or [""])[-1] if r.returncode else None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def spout_section(page, spouts, statuses, root):
    page.h2("Spouted bed: characteristic curves and solid fraction", "spout")
    for p, j in statuses:
        s = j.get("status")
        if s != "ok":
            page.p(f"{rel(p, root)}: the spout step {s}" + (f" (exit {j.get('rc')})" if "rc" in j else "")
                   + (f": {j.get('reason')}" if j.get("reason") else "") + (f"; log {j.get('log')}" if j.get("log")
                                                                            else "") + ".", cls="warn")
    stale = set()
    for p, j in statuses:  # the main job's spout step skipped or failed: a folder left by an earlier run is not this run
        if j.get("status") != "ok":
            stale.add(os.path.normpath(p[: -len(".status.json")]))
            if j.get("out_dir"):
                stale.add(os.path.normpath(j["out_dir"]))
    for d, j in spouts:
        if os.path.normpath(d) in stale or os.path.normpath(os.path.relpath(d)) in stale:
            page.p(f"{rel(d, root)}/ holds an earlier run's output (this job's spout step did not finish): "
                   "not reported.", cls="note")
            continue
        side = os.path.normpath(d) + ".json"  # the run's stdout JSON beside its folder (main job) names the set
        if not j.get("parameter_set") and os.path.isfile(side):
            sj = load_json(side, page)
            if isinstance(sj, dict) and sj.get("parameter_set"):
                j = dict(j, parameter_set=sj["parameter_set"])
        ums = j.get("u_ms_m_s") or {}
        meas = j.get("reference_measured_u_ms_m_s")
        page.h3(f"{rel(d, root)}: {j.get('load_g', '?')} g, protocol {j.get('protocol', '?')}"
                + (f", parameter set {j['parameter_set']}" if j.get("parameter_set") else ""))
        if j.get("reduced_run"):
            page.p(f"QUICK reduced run (coarse-grain ratio {fmt(j.get('coarse_grain_ratio'), 'g')}, "
                   f"{j.get('n_particles')} parcels): indicative only, not the full-scale prediction.", cls="note")
        rows = []
        for key, label in (("pressure_falling_branch", "pressure drop, falling branch"),
                           ("solid_fraction_channel", "solid-fraction channel (central plane)")):
            v = ums.get(key)
            dev = f"{100 * (v - meas) / meas:+.1f} %" if finite(v) and finite(meas) else "-"
            rows.append([label, fmt(v, ".2f", "not found"), fmt(meas, ".2f"), dev])
        page.table(["criterion", "simulated U_ms (m/s)", "measured U_ms (m/s, reference paper)", "deviation"], rows)
        page.p(f"dp_peak {fmt(j.get('dp_peak_pa'), '.0f')} Pa, dp_stable {fmt(j.get('dp_stable_pa'), '.0f')} Pa, "
               f"{fmt(j.get('simulated_time_s'), '.3g')} s simulated, drag {j.get('drag_law', '?')}, "
               f"turbulence {j.get('turbulence_model', '?')}.", cls="note")
        if j.get("notes"):
            page.p(f"Criteria notes: {tidy(j['notes']).strip()}", cls="note")
        pngs, err = run_plot_script("plot_spout.py", ["result.json", "curve.csv", "series.csv",
                                                      "plane_solid_fraction.csv"], d)
        if "curve.png" in pngs:
            page.png(pngs["curve.png"], "characteristic curve",
                     "Bed pressure drop against inlet velocity (rising and falling branches; the measured U_ms "
                     "of the reference paper and the simulated U_ms marked) and the time series (scripts/plot_spout.py).")
        if "solid_fraction_plane.png" in pngs:
            page.png(pngs["solid_fraction_plane.png"], "solid fraction on the central plane",
                     "Time-averaged solid fraction on the central plane y = 0, per velocity bin.")
        if err:
            page.p(f"plot_spout.py: {err}", cls="note")


def holds_section(page, holds, root):
    page.h2("Spouted bed: U_ms with intervals and P(spouting)", "holds")
    for d, j in holds:
        page.h3(f"{rel(d, root)}: {j.get('load_g', '?')} g, {j.get('n_holds', '?')} holds"
                + ("" if j.get("complete", True) else " (study not complete)"))
        meas = j.get("reference_measured_u_ms_m_s")
        rows = []
        for e in j.get("u_ms_estimates") or []:
            ci = e.get("ci95_m_s") or [None, None]
            v = e.get("u_ms_m_s")
            rows.append([e.get("criterion"), fmt(v, ".2f", "not found"),
                         f"[{fmt(ci[0], '.2f')}, {fmt(ci[1], '.2f')}]" if finite(v) else "-",
                         fmt(e.get("transition_width_m_s"), ".2f"), e.get("n_holds"), e.get("n_spouting", "-"),
                         e.get("n_undecided", "-"), e.get("reason", "") or "-"])
        page.table(["criterion", "U_ms (m/s)", "95 % interval (m/s)", "transition width (m/s)", "holds", "spouting",
                    "undecided", "reason"], rows)
        page.p(f"Measured U_ms (reference paper): {fmt(meas, '.2f')} m/s; model {j.get('model', 'cfd_dem')}"
               + (", reduced (quick) bed" if j.get("quick") or j.get("reduced_run") else "") + ".", cls="note")
        pngs, err = run_plot_script("plot_spout_holds.py", ["result.json", "holds.csv"], d)
        if "p_spouting.png" in pngs:
            page.png(pngs["p_spouting.png"], "P(spouting)",
                     "P(spouting) against U per criterion: holds at 0 or 1, undecided holds at 0.5, the fitted "
                     "logistic curve, U_ms with its 95 % band, the paper's measured U_ms dashed "
                     "(scripts/plot_spout_holds.py).")
        if err:
            page.p(f"plot_spout_holds.py: {err}", cls="note")


# ---------------------------------------------------------------- bed diagnosis
def bed_diagnosis_section(page, diags, root):
    page.h2("Spouted bed: what the simulation gets wrong about U_ms (demcal diagnose-bed)", "bed_diagnosis")
    for p, j in diags:
        page.h3(f"{rel(p, root)}: {len(j.get('studies') or [])} studies, primary criterion "
                f"{j.get('primary_criterion', '?')}")
        rows = []
        for v in j.get("deviations") or []:
            ci = v.get("deviation_ci95_m_s") or [None, None]
            rows.append([v.get("candidate"), v.get("scale"), v.get("load_g"), v.get("criterion"), v.get("n_holds"),
                         fmt(v.get("u_ms_m_s"), ".2f", "not bracketed"), fmt(v.get("measured_u_ms_m_s"), ".2f"),
                         fmt(v.get("deviation_m_s"), "+.2f"),
                         f"[{fmt(ci[0], '+.2f')}, {fmt(ci[1], '+.2f')}]" if finite(v.get("u_ms_m_s")) else "-",
                         "yes" if v.get("measured_inside") else ("no" if finite(v.get("u_ms_m_s")) else "-")])
        page.table(["candidate", "scale", "load (g)", "criterion", "holds", "U_ms (m/s)", "measured (m/s)",
                    "deviation (m/s)", "deviation 95 % (m/s)", "measured inside?"], rows)
        vrows = []
        for v in j.get("verdicts") or []:
            if v.get("verdict") == "not_run":
                continue
            eff = "; ".join(f"{e.get('load_g')} g: {fmt(e.get('effect_m_s'), '+.2f')}" for e in v.get("effects") or [])
            vrows.append([v.get("candidate"), v.get("scale"), v.get("verdict"), eff or "-", v.get("why")])
        if vrows:
            page.table(["candidate", "scale", "verdict", "effect per load (m/s)", "why"], vrows)
        not_run = sorted({v.get("candidate") for v in j.get("verdicts") or [] if v.get("verdict") == "not_run"}
                         - {v.get("candidate") for v in j.get("verdicts") or [] if v.get("verdict") != "not_run"})
        if not_run:
            page.p("Candidates without a study yet: " + ", ".join(not_run)
                   + " (scripts/run_bed_candidate.sh runs one).", cls="note")
        for c in j.get("conclusions") or []:
            page.p(c.get("summary", ""))


# ---------------------------------------------------------------- sensitivity
def sensitivity_section(page, studies, root):
    page.h2("Sensitivity of spouting to the coefficients", "sensitivity")
    for d, j in studies:
        outputs = j.get("outputs") or []
        page.h3(f"{rel(d, root)}: method {j.get('method')}, {j.get('context') or ''}, {j.get('n_points')} points "
                f"({j.get('n_failed', 0)} failed, {j.get('n_missing', 0)} missing)")
        page.table(["factor", "low", "base", "high"],
                   [[f.get("name"), fmt(f.get("low"), ".4g"), fmt(f.get("base"), ".4g"), fmt(f.get("high"), ".4g")]
                    for f in j.get("factors") or []])
        oat = j.get("oat") or []
        if oat and outputs:
            fig, axes = plt.subplots(1, len(outputs), figsize=(max(3.6 * len(outputs), 6), 0.5 * len(oat) + 1.8),
                                     squeeze=False)
            for ax, o in zip(axes[0], outputs):
                names = [r.get("factor") for r in oat]
                sw = [(r.get("swing") or {}).get(o) for r in oat]
                sw = [s if finite(s) else 0.0 for s in sw]
                order = np.argsort(np.abs(sw))
                ax.barh(np.arange(len(oat)), [sw[i] for i in order],
                        color=["tab:red" if sw[i] < 0 else "tab:blue" for i in order])
                ax.set_yticks(np.arange(len(oat)))
                ax.set_yticklabels([names[i] for i in order], fontsize=7)
                ax.axvline(0, color="k", lw=0.5)
                ax.set_title(o, fontsize=8)
                ax.set_xlabel("swing y(high) - y(low)", fontsize=7)
            fig.tight_layout()
            page.fig(fig, "sensitivity OAT", "One-at-a-time swings of each output over each factor's range "
                     "(tornado chart, largest at the top).")
            page.table(["factor", "output", "y_low", "y_high", "derivative", "normalised", "swing"],
                       [[r.get("factor"), o, fmt((r.get("y_low") or {}).get(o)), fmt((r.get("y_high") or {}).get(o)),
                         fmt((r.get("derivative") or {}).get(o)), fmt((r.get("normalised") or {}).get(o), ".3g"),
                         fmt((r.get("swing") or {}).get(o))] for r in oat for o in outputs])
        mo = (j.get("morris") or {}).get("factors") or []
        if mo and outputs:
            fig, axes = plt.subplots(1, len(outputs), figsize=(max(3.6 * len(outputs), 6), 3.4), squeeze=False)
            for ax, o in zip(axes[0], outputs):
                ms = [(f.get("mu_star") or {}).get(o) for f in mo]
                sg = [(f.get("sigma") or {}).get(o) for f in mo]
                x = np.arange(len(mo))
                ax.bar(x, [m if finite(m) else 0 for m in ms], color="tab:blue", label="mu*")
                ax.scatter(x, [s if finite(s) else 0 for s in sg], color="k", marker="_", s=200, label="sigma")
                ax.set_xticks(x)
                ax.set_xticklabels([f.get("factor") for f in mo], rotation=60, ha="right", fontsize=7)
                ax.set_title(o, fontsize=8)
                ax.legend(fontsize=7)
            fig.tight_layout()
            page.fig(fig, "sensitivity Morris", f"Morris elementary effects: mu* (bars) and sigma (marks), "
                     f"{(j.get('morris') or {}).get('trajectories')} trajectories.")
        dl = j.get("drag_law_effects") or []
        if dl:
            page.table(["drag law", "output", "y", "difference from the base law", "relative"],
                       [[e.get("drag_law"), o, fmt((e.get("y") or {}).get(o)), fmt((e.get("difference") or {}).get(o)),
                         fmt((e.get("relative") or {}).get(o), ".3g")] for e in dl for o in outputs])
        for fp in j.get("failed_points") or []:
            page.p(f"failed point {fp.get('id')}: {fp.get('error')}", cls="note")


# ---------------------------------------------------------------- main
def write_atomically(path, text):
    d = os.path.dirname(os.path.abspath(path))
    tmp = os.path.join(d, f".{os.path.basename(path)}.tmp.{os.getpid()}")
    with open(tmp, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    fd = os.open(d, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def main(argv):
    args = argv[1:]
    if not args or args[0] in ("-h", "--help"):
        print(__doc__.strip(), file=sys.stderr)
        return 0 if args else 2
    root, out, title, as_json = None, None, None, False
    i = 0
    while i < len(args):
        a = args[i]
        if a in ("--out", "--title"):
            if i + 1 >= len(args):
                print(f"demcal report: {a} needs a value", file=sys.stderr)
                return 2
            if a == "--out":
                out = args[i + 1]
            else:
                title = args[i + 1]
            i += 2
            continue
        if a == "--json":
            as_json = True
        elif root is None:
            root = a
        else:
            print(f"demcal report: unexpected argument {a}", file=sys.stderr)
            return 2
        i += 1
    if root is None or not os.path.isdir(root):
        print(f"demcal report: {root}: not a folder (give a main-job folder such as out/ or a study folder)",
              file=sys.stderr)
        return 2
    out = out or os.path.join(root, "report.html")
    page = Page(title or f"demcal report: {os.path.basename(os.path.abspath(root))}")
    found = discover(root, page)
    if not any(found[k] for k in ("fits", "diagnoses", "compares", "spouts", "holds", "sensitivity",
                                  "bed_diagnoses")):
        print(f"demcal report: {root}: none of the known inputs found (looked in it and up to {MAX_DEPTH} folders "
              f"down for {LOOKED_FOR})", file=sys.stderr)
        return 2
    if found["fits"]:
        fits_section(page, found["fits"], root)
        outliers_section(page, found["fits"], root)
    if found["diagnoses"]:
        diagnosis_section(page, found["diagnoses"], root)
    if found["compares"]:
        compare_section(page, found["compares"], root)
    if found["spouts"] or [s for s in found["status"] if s[1].get("status") != "ok"]:
        spout_section(page, found["spouts"], found["status"], root)
    if found["holds"]:
        holds_section(page, found["holds"], root)
    if found["bed_diagnoses"]:
        bed_diagnosis_section(page, found["bed_diagnoses"], root)
    if found["sensitivity"]:
        sensitivity_section(page, found["sensitivity"], root)
    try:
        write_atomically(out, page.html(root))
    except OSError as e:
        print(f"demcal report: {out}: cannot write ({e})", file=sys.stderr)
        return 2
    counts = {k: len(v) for k, v in found.items() if k != "status"}
    print(f"demcal report: wrote {out} ({page.figures} figures; sections: {', '.join(page.sections)})",
          file=sys.stderr)
    for w in page.warnings:
        print(f"demcal report: warning: {w}", file=sys.stderr)
    if as_json:
        print(json.dumps({"report": out, "sections": page.sections, "figures": page.figures, "inputs": counts,
                          "warnings": page.warnings}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
