#!/usr/bin/env bash
# The expensive members of the top-bounded fixed-bed test (issue 13 point 1,
# docs/cfd.md "Session 17: the surface layer's top"): the cheap members are
# TopBoundedBeds/FixedBedFinalPath.* in the ctest suite; these beds take
# minutes (the pour of D/d 39.9 alone 60-90 s), so they run here.
#
# Path: `demcal fixed-bed --mapping kernel --cut-faces open --face-drag series
# --drag-evaluation resistance --wall-drag particle --particle-voidage centred
# --kernel-side-wall image --particle-voidage-volume voronoi
# --wall-drag-voidage slab --particle-voidage-ends-m d
# --particle-voidage-cell-top own` (the same path through bench/fixed_bed_table,
# one packing per bed and the three Re_p on it), on the default grid (3 d) and
# two finer ones (2 d, 1.5 d), at Re_p 1, 58.5, 200. Reference: Ergun (1952) x
# Eisfeld & Schnitzlein (2001) summed over the bed's axial voidage profile
# (AxialProfileErgun_pa, the ASSUMED layer-by-layer extension). Passes when
# every row is within 5 % (the issue's) and the three grids agree within 3
# points at each Re_p (the cheap members' kGridSpreadTopBounded).
#
# Usage: scripts/fixed_bed_top_bounded.sh [BUILD_DIR [SEEDS [BEDS]]]
#   BUILD_DIR  default build (needs bench/fixed_bed_table built)
#   SEEDS      default "2026"; e.g. "2026 2027"
#   BEDS       default "0.05:0.05 0.08:0.05 0.117:0.02" (D_m:H_m: D/d 17.1 and
#              27.3 at 5 cm, 39.9 at 2 cm target, H_eq 1.93 cm)
# TOP=centre (environment) runs the same path with the option off (the
# default top, the plane through the highest centre): D/d 39.9 then fails
# (docs/cfd.md "Session 17"), which shows the check can fail.
# RE_U (environment): the superficial velocities, comma list (m/s), default
#   "0.00513,0.3,1.026" (Re_p 1, 58.5, 200 for d = 2.93 mm in air; U = Re_p x
#   0.00513 m/s). The checks are the same for any list (5 % on every row, the
#   three grids within 3 points at each Re_p).
# CSV_DIR (environment): if set, each bed's raw fixed_bed_table CSV is also
#   written there as D<D>_H<H>_s<seed>.csv.
# Full range (issue 13 point 1: D/d 8-40 x 2-6 cm x Re_p 1-200; docs/cfd.md
# "Session 18"): D/d 8.0, 10.2, 17.1, 27.3, 39.9 x 2, 3, 4, 5, 6 cm target,
# seed 2026, in two calls (Re_p 1, 5, 20, 58.5, 117, 200 where cheap; the
# default three at D/d 27.3 and at 39.9 between):
#   RE_U=0.00513,0.02565,0.1026,0.3,0.6,1.026 scripts/fixed_bed_top_bounded.sh \
#     build 2026 "0.0234:0.02 0.0234:0.03 0.0234:0.04 0.0234:0.05 0.0234:0.06
#     0.03:0.02 0.03:0.03 0.03:0.04 0.03:0.05 0.03:0.06 0.05:0.02 0.05:0.03
#     0.05:0.04 0.05:0.05 0.05:0.06 0.117:0.02 0.117:0.06"
#   scripts/fixed_bed_top_bounded.sh build 2026 "0.08:0.02 0.08:0.03 0.08:0.04
#     0.08:0.05 0.08:0.06 0.117:0.03 0.117:0.04 0.117:0.05"
# Measured (Session 18, bed by bed, beside the study queue and one other bed,
# one thread, niced: about half a core): 19 min for the first call (17 beds;
# D/d 39.9 at 6 cm 12 min of it) and 30 min for the second (8 beds), 49 min
# in all; every bed PASS (-3.1..+2.9 % at seed 2026).
# Measured (Session 17, 2-core machine beside the study queue, one thread,
# niced): 5.5 minutes for the default three beds (seed 2027), the pours most
# of it.
# Output: the rows and a verdict; exit 0 pass, 1 fail, 2 usage.
set -u
BUILD=${1:-build}
SEEDS=${2:-2026}
BEDS=${3:-"0.05:0.05 0.08:0.05 0.117:0.02"}
TABLE="$BUILD/fixed_bed_table"
[ -x "$TABLE" ] || { echo "fixed_bed_top_bounded: $TABLE not built" >&2; exit 2; }
d=0.00293
top=${TOP:-own}
case "$top" in own|centre) ;; *) echo "fixed_bed_top_bounded: TOP=$top: must be own or centre" >&2; exit 2;; esac
path="kernel:DX:0:open:series:resistance:pwall:centred:0:notop:0.3:sidewall:volume=voronoi:wallvoid=slab:ends=$d:top=$top"
cases=""
for dx in 0.00879 0.00586 0.0044; do cases="$cases;${path//DX/$dx}"; done
cases=${cases#;}
RE_U=${RE_U:-0.00513,0.3,1.026}
n_u=$(echo "$RE_U" | tr ',' '\n' | grep -c .)
fail=0
for seed in $SEEDS; do
  for bed in $BEDS; do
    D=${bed%%:*}; H=${bed##*:}
    out=$(OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} "$TABLE" "$D" "$H" "$RE_U" "$cases" "$seed" 2>/dev/null)
    rc=$?
    [ -n "${CSV_DIR:-}" ] && { mkdir -p "$CSV_DIR"; printf '%s\n' "$out" > "$CSV_DIR/D${D}_H${H}_s${seed}.csv"; }
    if [ $rc -ne 0 ]; then echo "FAIL D $D H $H seed $seed: fixed_bed_table exit $rc"; fail=1; continue; fi
    /usr/bin/python3 - "$D" "$H" "$seed" <<PY || fail=1
import sys
D, H, seed = sys.argv[1:4]
rows = [l.split(",") for l in """$out""".strip().splitlines()]
head, rows = rows[0], rows[1:]
ix = {k: i for i, k in enumerate(head)}
ok = True
by_re = {}
for r in rows:
    dev = float(r[ix["dev_axial_wall"]])
    re_p, cell = r[ix["Re_p"]], float(r[ix["cell_m"]])
    conv = r[ix["converged"]] == "1"
    by_re.setdefault(re_p, []).append(dev)
    verdict = "ok  " if abs(dev) < 0.05 and conv else "FAIL"
    ok &= verdict == "ok  "
    print("%s top $top D/d %s H_eq %s m seed %s dx %.2f d Re_p %s: dp / (Ergun x E&S over the axial profile) - 1 = %+.4f%s"
          % (verdict, r[ix["D_over_d"]], r[ix["H_m"]], seed, cell / 0.00293, re_p, dev, "" if conv else " (not converged)"))
for re_p, devs in by_re.items():
    spread = max(devs) - min(devs)
    if len(devs) != 3 or spread >= 0.03:
        ok = False
        print("FAIL D %s H %s seed %s Re_p %s: the three grids spread %.4f (want < 0.03)" % (D, H, seed, re_p, spread))
sys.exit(0 if ok and len(rows) == 3 * $n_u else 1)
PY
  done
done
[ $fail -eq 0 ] && echo "fixed_bed_top_bounded: PASS" || echo "fixed_bed_top_bounded: FAIL"
exit $fail
