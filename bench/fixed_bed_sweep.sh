#!/usr/bin/env bash
# The parameterised fixed bed beyond the fast suite (issue 13 point 1; docs/cfd.md
# "Session 10"): for each (column D, bed height H) one packing (seed 2026), the
# gas on three grids (3 d = default, 2 d, 1.5 d) at Re_p 1, 19.5, 58.5 and 200,
# with the particle-centred voidage (kernel half-width 2 d) in the resistance
# sum, the wall drag seen by the same kernel (wall_drag_at particle), open
# cut faces, the series face rule and the kernel mapping of half-width 2 d
# (every length fixed in particle diameters, none in cells) with its
# side-wall image (MappingOptions::kernel_reflect_side_wall); one comparison
# case per bed: the session-7 path (interpolated voidage, cell wall drag,
# kernel mapping of half-width d) on the default grid. Prints fixed_bed_table's CSV rows
# (dev: against Ergun at the bed's voidage; dev_wall: against Ergun x the
# Eisfeld & Schnitzlein 2001 factor, the reference where D/d < 20) and
# a PASS/FAIL column per row against 5 % (pass5: the reference, Ergun x
# E&S where D/d < 20 and Ergun above; pass5_es: Ergun x E&S at every D/d, the
# reference of the parameterised test, tests/cfd/test_packed_bed_resolution.cpp).
# Usage: bench/fixed_bed_sweep.sh BUILD_DIR ["D:H D:H ..."]  (niced; hours for all beds)
# Environment: FIXED_BED_US (superficial velocities, default Re_p 1, 19.5,
# 58.5, 200), FIXED_BED_COMPARE=0 leaves the session-7 comparison case out,
# FIXED_BED_SIDEWALL=renormalise drops the mapping's side-wall image (the
# first gas table of docs/cfd.md "Session 10"; default: with it, the last),
# FIXED_BED_SEED (the packing, default 2026; docs/cfd.md "Session 11" also
# ran 2027). The rows of docs/cfd.md "Session 11" come from
# FIXED_BED_US="0.00513,0.3,1.026" FIXED_BED_COMPARE=0 on these beds (or the test).
set -euo pipefail
build=${1:-build}
beds=${2:-"0.0234:0.05 0.08:0.05 0.05:0.02 0.0234:0.02 0.117:0.02 0.03:0.06 0.05:0.05 0.117:0.06 0.117:0.05 0.08:0.02 0.08:0.06"}
seed=${FIXED_BED_SEED:-2026}
d=0.00293
us=${FIXED_BED_US:-"0.00513,0.1,0.3,1.026"}
for bed in $beds; do
  D=${bed%%:*}; H=${bed##*:}
  cases=""
  for dx in 0.00879 0.00586 0.0044; do
    cases="${cases}kernel:${dx}:0.00586:open:series:resistance:pwall:centred:0.00586:notop:0.3:${FIXED_BED_SIDEWALL:-sidewall};"
  done
  if [ "${FIXED_BED_COMPARE:-1}" != 0 ]; then
    cases="${cases}kernel:0.00879:${d}:open:series:resistance:wall:interpolated"
  fi
  nice -n 10 "$build/fixed_bed_table" "$D" "$H" "$us" "$cases" "$seed" |
    awk -F, 'NR==1{print $0",ref,pass5,pass5_es"; next}
             {ref = ($2 < 20) ? $24 : $22; a = ref < 0 ? -ref : ref; w = $24 < 0 ? -$24 : $24;
              print $0 "," (($2 < 20) ? "ergun_x_es" : "ergun") "," ((a <= 0.05) ? "PASS" : "FAIL") "," ((w <= 0.05) ? "PASS" : "FAIL")}'
done
