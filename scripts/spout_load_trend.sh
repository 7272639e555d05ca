#!/usr/bin/env bash
# System-level diagnosis of the spouted bed (issue 6): how does the deviation
# of the predicted minimum spouting velocity from the measured one change with
# the load, and which candidate cause changes that trend?
#
#   scripts/spout_load_trend.sh [BUILD_DIR] [OUT_DIR] [CANDIDATES]
#     CANDIDATES  default "baseline k_epsilon di_felice beetstra wall_friction_half"
#   Env: LOADS (default "400 300 200"), QUICK (default 1: --quick runs),
#        PARAMS (default experiments_data/parameter_sets/measured.toml).
#
# Each candidate is one change against the baseline (Gidaspow, laminar, the
# measured set): the paper's turbulence model (k_epsilon), another drag law
# (di_felice, beetstra), or the particle-wall static friction halved
# (wall_friction_half: a written parameter-set copy). Geometry candidates
# (Venturi throat, cone angle and bottom diameter along their correlated
# uncertainty) need edited geometry files: pass them as
# "geometry:PATH" candidates. Runs that exist (result.json) are not redone,
# so a killed study resumes. The table goes to OUT_DIR/load_trend.md with the
# deviation at each load and the trend d(200 g) - d(400 g) per candidate,
# next to the reference paper's own deviations (0.9, 6.9, 20.5 %; trend
# +19.6 points).
# Criteria: solid_fraction_channel is the two-closed-bins rule (default since
# 2026-12-13), solid_fraction_first_closed_bin the single-bin rule; runs made
# before that rule: `demcal spout --reanalyse DIR` first.
# Cost: one quick run is 5-17 minutes on one core (docs/spouted_bed.md).
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
BUILD="${1:-$ROOT/build}"
OUT="${2:-$ROOT/out/load_trend}"
CANDS="${3:-baseline k_epsilon di_felice beetstra wall_friction_half}"
LOADS="${LOADS:-400 300 200}"
PARAMS="${PARAMS:-$ROOT/experiments_data/parameter_sets/measured.toml}"
QUICK="${QUICK:-1}"
BIN="$BUILD/demcal"
[ -x "$BIN" ] || { echo "spout_load_trend.sh: $BIN not built" >&2; exit 2; }
mkdir -p "$OUT"
export OMP_NUM_THREADS="${OMP_NUM_THREADS:-1}" OMP_WAIT_POLICY=passive
for C in $CANDS; do
  args=(); params="$PARAMS"
  case "$C" in
    baseline) ;;
    k_epsilon) args=(--turbulence k_epsilon) ;;
    di_felice|beetstra|wen_yu|koch_hill|ergun) args=(--drag-law "$C") ;;
    wall_friction_half)
      params="$OUT/params_wall_friction_half.toml"
      /usr/bin/python3 - "$PARAMS" "$params" <<'PY'
import re, sys
src, dst = sys.argv[1], sys.argv[2]
text = open(src).read()
m = re.search(r"(\[pw\][^\[]*?static_friction\s*=\s*)([0-9.eE+-]+)", text, re.S)
if not m:
    sys.exit(f"{src}: no pw.static_friction")
text = text[:m.start(2)] + repr(float(m.group(2)) / 2) + text[m.end(2):]
text = re.sub(r'name\s*=\s*"([^"]*)"', r'name = "\1_wall_friction_half"', text, count=1)
open(dst, "w").write(text)
PY
      ;;
    geometry:*) args=(--geometry "${C#geometry:}") ;;
    *) echo "spout_load_trend.sh: unknown candidate $C" >&2; exit 2 ;;
  esac
  for L in $LOADS; do
    name="${C//[:\/.]/_}_${L}g"
    [ -s "$OUT/$name/result.json" ] && { echo "== $name: done, skipped" >&2; continue; }
    echo "== $name" >&2
    q=(); [ "$QUICK" = 1 ] && q=(--quick)
    "$BIN" spout "${q[@]}" --load-g "$L" --params "$params" "${args[@]}" --out "$OUT/$name" --resume --json \
      > "$OUT/$name.json" 2> "$OUT/$name.log" || echo "== $name FAILED (see $OUT/$name.log)" >&2
  done
done
/usr/bin/python3 - "$OUT" $CANDS <<'PY'
import json, os, sys
out, cands = sys.argv[1], sys.argv[2:]
rows = ["| candidate | criterion | dev 400 g | dev 300 g | dev 200 g | trend d(200) - d(400) |", "|---|---|---|---|---|---|"]
for c in cands:
    for crit in ("solid_fraction_channel", "solid_fraction_first_closed_bin", "pressure_falling_branch"):
        d = {}
        for L in (400, 300, 200):
            p = os.path.join(out, f"{c.replace(':', '_').replace('/', '_').replace('.', '_')}_{L}g", "result.json")
            if os.path.exists(p):
                r = json.load(open(p))
                if crit == "solid_fraction_first_closed_bin":
                    u = r.get("u_ms_solid_fraction_first_closed_bin_m_s")  # absent: run older than the two-bin rule
                else:
                    u = r["u_ms_m_s"][crit]
                if u is not None:
                    m = r["reference_measured_u_ms_m_s"]  # the reference paper's, written by the run
                    d[L] = 100 * (u - m) / m
        f = lambda L: f"{d[L]:+.1f} %" if L in d else "n/a"
        t = f"{d[200] - d[400]:+.1f} points" if 200 in d and 400 in d else "n/a"
        rows.append(f"| {c} | {crit} | {f(400)} | {f(300)} | {f(200)} | {t} |")
rows.append("| reference paper (its CFD-DEM, k-epsilon, Gidaspow) | its criterion | -0.9 % | -6.9 % | -20.5 % | -19.6 points |")
open(os.path.join(out, "load_trend.md"), "w").write("\n".join(rows) + "\n")
print("\n".join(rows))
PY
