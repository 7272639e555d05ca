#!/bin/bash
# the frozen full-scale 400 g bed at equal flow rate: shipped inlet at 18 m/s against the 24.30 mm inlet at 18 x 1.20187 m/s
cd /work/main
B=bench/work/spout_full/develop/bed_checkpoint.h5
O="--simulated-time-s 0.05 --average-time-s 0.025 --cell-sizes-m 6.76e-3 7.62e-3 8.79e-3 --threads 1 --json"
nice -n 5 build/demcal gci --bed $B $O --inlet-velocity-m-s 18 --out /work/runs/s17/gci_ship_18.json > /work/runs/s17/gci_ship_18.stdout 2> /work/runs/s17/gci_ship_18.log
nice -n 5 build/demcal gci --bed $B $O --geometry experiments_data/spouted_bed/candidates/geometry_inlet_24p30mm.toml --inlet-velocity-m-s 21.633580246913579 --out /work/runs/s17/gci_inlet_21.63.json > /work/runs/s17/gci_inlet.stdout 2> /work/runs/s17/gci_inlet.log
echo done
