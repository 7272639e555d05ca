# Sourced by bench/compare_liggghts.sh and bench/check_liggghts_history.sh:
# exports a LIGGGHTS start state with its contact history for demcal.
#   liggghts_export_start_state
# In the current folder, with model.in (bench.in's model on the bed, no run
# line) and DUMP_COLS / DUMP_FMT set, writes start.dump (the spheres),
# pair_history.txt ("id1 id2 flag s1 s2 s3": the pair springs of
# `compute pair/gran/local id history`) and wall_history.txt ("id s1 s2 s3
# facet": the primitive walls keep their springs in the per-atom fixes
# history_zwall / history_cwall, which compute wall/gran/local does not
# cover; demcal's bench walls: floor = facet slot 0, cylinder = slot 1).
liggghts_export_start_state() {
  cp model.in export.in
  cat >>export.in <<EOT
write_dump all custom start.dump $DUMP_COLS $DUMP_FMT
compute cpl all pair/gran/local id history
dump dpl all local 1 pair_history.dump c_cpl[1] c_cpl[2] c_cpl[3] c_cpl[4] c_cpl[5] c_cpl[6]
dump_modify dpl format "%.17g %.17g %.17g %.17g %.17g %.17g"
dump dwh all custom 1 wall_history.dump id f_history_zwall[1] f_history_zwall[2] f_history_zwall[3] f_history_cwall[1] f_history_cwall[2] f_history_cwall[3]
dump_modify dwh format "%d %.17g %.17g %.17g %.17g %.17g %.17g"
run 0
EOT
  liggghts -in export.in -log none -echo none >export.out
  awk 'f && NF == 6 {print} /^ITEM: ENTRIES/ {f = 1}' pair_history.dump >pair_history.txt
  awk 'f && NF == 7 { if ($2 != 0 || $3 != 0 || $4 != 0) print $1, $2, $3, $4, 0;
                      if ($5 != 0 || $6 != 0 || $7 != 0) print $1, $5, $6, $7, 1 } /^ITEM: ATOMS/ {f = 1}' \
    wall_history.dump >wall_history.txt
}
