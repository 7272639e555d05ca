#!/usr/bin/env bash
# Runs a queue of U_ms holds studies one after another (each over 2 MPI
# ranks, scripts/run_bed_candidate.sh), skipping the finished ones, so that
# hours of studies can be left running and picked up by the next session:
# rerun the same command and it continues where it stopped (finished holds
# kept, a running hold from its checkpoint).
#
#   scripts/run_study_queue.sh QUEUE_FILE
#
# QUEUE_FILE: one study per line, "CANDIDATE LOAD_G quick|full OUT_DIR
# [MAX_HOLDS]" ('#' comments and blank lines skipped), e.g.
#   baseline   200 quick /work/runs/study_200g_quick 12
#   turbulence 400 quick /work/runs/cand_turbulence_400g_quick 12
# experiments_data/spouted_bed/study_queue.txt is the queue the sessions
# work through (docs/validation.md "Bed-level diagnosis"). A study counts as
# finished when OUT_DIR/result.json says complete with at least MAX_HOLDS
# holds. NICE=n lowers the priority of every study. Exit 0 when every study
# ran or was finished, 1 when one failed (the queue goes on past it).
set -uo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
[[ $# -eq 1 && -f $1 ]] || { echo "usage: scripts/run_study_queue.sh QUEUE_FILE" >&2; exit 2; }
n=0
failed=0
while read -r cand load scale out max rest; do
  [[ -z ${cand:-} || $cand == \#* ]] && continue
  n=$((n + 1))
  max=${max:-12}
  if [[ -f $out/result.json ]] && /usr/bin/python3 -c "
import json, sys
r = json.load(open(sys.argv[1]))
sys.exit(0 if r.get('complete') and r.get('n_holds', 0) >= int(sys.argv[2]) else 1)" "$out/result.json" "$max"; then
    echo "queue: $n $cand $load g $scale: finished ($out)"
    continue
  fi
  echo "queue: $n $cand $load g $scale -> $out ($max holds) start $(date -u +%FT%TZ)"
  MAX_HOLDS=$max "$ROOT/scripts/run_bed_candidate.sh" "$cand" "$load" "$scale" "$out" < /dev/null
  rc=$?
  echo "queue: $n $cand $load g $scale end rc=$rc $(date -u +%FT%TZ)"
  # a stop by signal (143/130) ends the queue; rerun to continue
  [[ $rc -eq 143 || $rc -eq 130 ]] && exit $rc
  [[ $rc -ne 0 ]] && failed=1
done < "$1"
exit $failed
