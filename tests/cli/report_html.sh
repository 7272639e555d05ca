#!/usr/bin/env bash
# demcal report (issue 15): the HTML page of a study folder built here with
# cheap demcal commands, then rendered in headless Chromium (Debian
# `chromium`; scripts/install_deps.sh --viewers).
# Fixture (about 25 s of CPU): `demcal fit` of the first 24 rows of the
# shipped experiments_data/synthetic/free_fall.csv (particle-particle; its
# robust-scale residuals flag rows, so the outlier table is drawn),
# `demcal synth` (14 particle-wall drops with a hidden velocity-dependent
# restitution) and `demcal diagnose --no-dem-check` of them, `demcal compare` of the measured and literature
# sets on them, a holds study with the constructed classifier (--model
# synthetic), a sensitivity study with the analytic model, and a tiny
# points-protocol spout run (400 parcels, two 5 ms points).
# Checks:
#  - `demcal report` of an empty folder exits 2 and names what it looked for;
#    of a missing folder exits 2;
#  - `demcal report DIR --json` exits 0 and reports every section (fits,
#    outliers, diagnosis, compare, spout, holds, bed diagnosis, sensitivity) and 8 figures
#    (fit, residuals, comparison, curve, solid fraction, P(spouting), OAT,
#    Morris); the outlier table lists the rows the fit JSON flags;
#  - the page is self-contained: every <img> is a data:image/png;base64 URI,
#    no src/href/url() points at http(s) or at a file;
#  - Chromium (--headless --dump-dom) loads the page with a checker script
#    put first in <head>: every image complete with naturalWidth > 0, no
#    script error (window 'error' events, and no "Uncaught" in the console
#    log); the same checker on a copy with one broken image and one throwing
#    script reports both (the check is not vacuous).
# Exit 77 (ctest SKIPPED) after the report checks when chromium is absent.
set -u
DEMCAL="$1"; ROOT="$2"
PY=/usr/bin/python3
TMP=$(mktemp -d); trap 'rm -rf "$TMP"' EXIT
export OMP_NUM_THREADS=1 OMP_WAIT_POLICY=passive
SETS="$ROOT/experiments_data/parameter_sets"
fail=0
ok() { echo "ok   $*"; }
bad() { echo "FAIL $*"; fail=1; }
run() { "$DEMCAL" "$@" 2>> "$TMP/fixture.log" || { bad "demcal $1 (exit $?)"; tail -5 "$TMP/fixture.log"; }; }

# ---- bad input ----
mkdir -p "$TMP/empty"
"$DEMCAL" report "$TMP/empty" > /dev/null 2> "$TMP/e.err"; rc=$?
[ $rc -eq 2 ] && grep -q "looked in it" "$TMP/e.err" && grep -q "sensitivity.json" "$TMP/e.err" \
  && ok "empty folder exits 2: $(cut -c1-120 "$TMP/e.err")..." || { bad "empty folder: rc $rc"; cat "$TMP/e.err"; }
"$DEMCAL" report "$TMP/missing" > /dev/null 2> "$TMP/m.err"; rc=$?
[ $rc -eq 2 ] && ok "missing folder exits 2: $(cat "$TMP/m.err")" || { bad "missing folder: rc $rc"; cat "$TMP/m.err"; }

# ---- the fixture: cheap demcal commands ----
S="$TMP/study"; mkdir -p "$S/data"
run synth --test free_fall --params "$SETS/measured.toml" --out "$S/data/free_fall.csv" --seed 7 --trials 14 --pair pw \
  --hidden-effect velocity_dependent_restitution
head -n 30 "$ROOT/experiments_data/synthetic/free_fall.csv" > "$TMP/free_fall_24.csv"  # 5 comment lines, header, 24 rows
run fit --test free_fall --params "$SETS/measured.toml" --data "$TMP/free_fall_24.csv" --json > "$S/fit_free_fall.json"
run diagnose --test free_fall --params "$SETS/measured.toml" --data "$S/data/free_fall.csv" --no-dem-check --no-plots \
  --out-dir "$S/diagnose_free_fall" --json > "$S/diagnose_free_fall.json"
run compare --sets "$SETS/measured.toml,$SETS/literature_xiao2017.toml" --data "$S/data" --json > "$S/compare.json"
run spout --protocol holds --model synthetic --synthetic-u50 12.3 --synthetic-width 0.3 --synthetic-seed 4 \
  --params "$SETS/measured.toml" --load-g 400 --quick --no-plots --max-holds 14 --out "$S/holds" > /dev/null
run sensitivity --model analytic --params "$SETS/measured.toml" --method both --trajectories 4 --levels 4 --seed 11 \
  --drag-laws gidaspow,wen_yu --out "$S/sensitivity" > /dev/null
run diagnose-bed --manifest "$ROOT/experiments_data/spouted_bed/bed_diagnosis.toml" --out "$S/diagnose_bed.json"
run spout --params "$SETS/measured.toml" --load-g 400 --particles 400 --coarse-grain 1.5 --cell-size-m 0.00879 \
  --coupling-interval 8 --protocol points --velocities 6,10 --point-time 0.005 --average-time 0.0025 \
  --checkpoint-every 0 --no-plots --out "$S/spout_tiny" > /dev/null

# ---- the report ----
"$DEMCAL" report "$S" --json > "$TMP/report.json" 2> "$TMP/report.err"; rc=$?
[ $rc -eq 0 ] || { bad "demcal report: exit $rc"; cat "$TMP/report.err"; exit 1; }
$PY - "$TMP/report.json" "$S/report.html" <<'EOF' && ok "report: every section, 8 figures, the flagged rows, all images base64 PNG data URIs, no external reference" || bad "report contents"
import json, re, sys
j = json.load(open(sys.argv[1]))
want = ["fits", "outliers", "diagnosis", "compare", "spout", "holds", "bed_diagnosis", "sensitivity"]
assert j["sections"] == want, j["sections"]
assert j["report"] == sys.argv[2], j["report"]
assert j["figures"] == 8, j["figures"]
assert not j["warnings"], j["warnings"]
h = open(sys.argv[2]).read()
srcs = re.findall(r'<img[^>]*\ssrc="([^"]*)"', h)
assert len(srcs) == 8, len(srcs)
assert all(s.startswith("data:image/png;base64,") and len(s) > 1000 for s in srcs), [s[:40] for s in srcs]
assert not re.search(r'(src|href)="(https?:|file:|//)', h), "external reference"
assert "url(" not in h, "CSS url()"
assert "<script" not in h.lower(), "the page has no script of its own"
assert "velocity_dependent_restitution" in h  # the named cause
fit = json.load(open(sys.argv[2].replace("report.html", "fit_free_fall.json")))
assert fit["outliers"], "the fixture's fit flags no row"
for o in fit["outliers"]:  # each flagged row in the outlier table: file line, row, pair
    assert re.search(r"<tr><td>%d</td><td>%d</td><td>%s</td>" % (o["line"], o["row"], o["pair"]), h), o
EOF

command -v chromium > /dev/null || { echo "SKIP: chromium not found (Debian package chromium: scripts/install_deps.sh --viewers); report checks above passed: $([ $fail -eq 0 ] && echo yes || echo NO)"; [ $fail -eq 0 ] && exit 77 || exit 1; }
# the checker runs first: it records every error event (script errors and failed resource loads) and, on load,
# writes the image states into <pre id="demcal-check">
$PY - "$S/report.html" "$TMP/checked.html" <<'EOF'
import sys
h = open(sys.argv[1]).read()
checker = """<script>
window.__demcalErrors = [];
window.addEventListener('error', function (e) {
  window.__demcalErrors.push(e.message ? String(e.message) : ('resource error: ' + (e.target && e.target.tagName)));
}, true);
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var broken = imgs.filter(function (i) { return !(i.complete && i.naturalWidth > 0); }).map(function (i) { return i.alt; });
  var pre = document.createElement('pre');
  pre.id = 'demcal-check';
  pre.textContent = 'DEMCAL_CHECK ' + JSON.stringify({images: imgs.length, broken: broken,
    widths: imgs.map(function (i) { return i.naturalWidth; }), errors: window.__demcalErrors});
  document.body.appendChild(pre);
});
</script>"""
assert "<head>" in h
open(sys.argv[2], "w").write(h.replace("<head>", "<head>" + checker, 1))
EOF
timeout 90 chromium --headless --no-sandbox --disable-gpu --no-first-run --user-data-dir="$TMP/chromium" \
  --enable-logging=stderr --v=0 --virtual-time-budget=10000 --dump-dom "file://$TMP/checked.html" \
  > "$TMP/dom.html" 2> "$TMP/chromium.err"; rc=$?
[ $rc -eq 0 ] || { bad "chromium exit $rc"; tail -5 "$TMP/chromium.err"; }
$PY - "$TMP/dom.html" "$TMP/chromium.err" <<'EOF' && ok "chromium: $(grep -o 'DEMCAL_CHECK {"images":[0-9]*' "$TMP/dom.html" | cut -d: -f2) images loaded (naturalWidth > 0), no script error" || bad "chromium check"
import html, json, re, sys
dom = open(sys.argv[1]).read()
m = re.search(r"DEMCAL_CHECK (\{.*?\})</pre>", dom, re.S)
assert m, "no check element in the DOM: the checker did not run"
c = json.loads(html.unescape(m.group(1)))
print("     ", {k: v for k, v in c.items() if k != "widths"}, "widths", c["widths"])
assert c["images"] == 8 and not c["broken"] and all(w > 0 for w in c["widths"]), c
assert not c["errors"], c["errors"]
log = open(sys.argv[2], errors="replace").read()
assert "Uncaught" not in log, [l for l in log.splitlines() if "Uncaught" in l]
EOF
# the checker itself: a copy with a broken image and a script that throws must be caught
sed 's|</body>|<img alt="broken" src="data:image/png;base64,AAAA"><script>throw new Error("demcal-test-error")</script></body>|' \
  "$TMP/checked.html" > "$TMP/bad.html"
timeout 90 chromium --headless --no-sandbox --disable-gpu --no-first-run --user-data-dir="$TMP/chromium" \
  --enable-logging=stderr --v=0 --virtual-time-budget=10000 --dump-dom "file://$TMP/bad.html" \
  > "$TMP/bad_dom.html" 2> "$TMP/bad_chromium.err"
$PY - "$TMP/bad_dom.html" <<'EOF' && ok "the checker catches a broken image and a script error" || bad "the checker missed a planted fault"
import html, json, re, sys
m = re.search(r"DEMCAL_CHECK (\{.*?\})</pre>", open(sys.argv[1]).read(), re.S)
c = json.loads(html.unescape(m.group(1)))
assert c["broken"] == ["broken"], c["broken"]
assert any("demcal-test-error" in e for e in c["errors"]), c["errors"]
EOF
[ $fail -eq 0 ] && echo "all report checks passed" || exit 1
