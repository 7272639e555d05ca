#!/usr/bin/env bash
# A full-scale U_ms study (issue 12): `demcal spout --protocol holds` over
# 2 MPI ranks of one thread each (2 holds per round), resumable. Rerun the
# same command to continue: finished holds are kept, a running hold goes on
# from its checkpoint (docs/reliability.md "Interrupts"), so a study of
# hours can be spread over sessions that end without warning.
#
#   scripts/run_holds_study.sh LOAD_G SET.toml OUT_DIR [extra demcal spout options]
#   scripts/run_holds_study.sh 400 experiments_data/parameter_sets/measured.toml /work/runs/study_400g_full_ci10
#
# Defaults: coupling interval 10 (validated against 5 at full scale in developed spouting,
# docs/cfd.md "Coupling interval"), 12 holds, the fill made by
# `bench/spout_step.sh full` when LOAD_G is 400 and it exists (else the
# command fills into OUT_DIR). RANKS=N for another rank count, NICE=n to
# lower the priority, INTERVAL=N and MAX_HOLDS=N to change those two. Cost: docs/spouted_bed.md section 9, "Cost of the design".
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
[[ $# -ge 3 ]] || { echo "usage: scripts/run_holds_study.sh LOAD_G SET.toml OUT_DIR [extra options]" >&2; exit 2; }
LOAD=$1; SET=$2; OUT=$3; shift 3
BIN=${DEMCAL:-$ROOT/build/demcal}
[[ -x $BIN ]] || { echo "run_holds_study.sh: $BIN not built (bash scripts/build.sh)" >&2; exit 2; }
BED=()
FILL=$ROOT/bench/work/spout_full/develop/bed_checkpoint.h5
QUICK=0
for arg in "$@"; do [[ $arg == --quick ]] && QUICK=1; done
# The full-scale fill only for a full-scale study (a quick one fills its own parcels).
[[ $LOAD == 400 && -f $FILL && $QUICK == 0 ]] && BED=(--bed "$FILL")
mkdir -p "$OUT"
echo "START $(date -u +%FT%TZ) load $(cut -d' ' -f1-3 /proc/loadavg)" >>"$OUT/driver.log"
rc=0
OMP_NUM_THREADS=1 OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive} nice -n "${NICE:-0}" \
  mpirun --allow-run-as-root -np "${RANKS:-2}" "$BIN" spout --protocol holds --load-g "$LOAD" --params "$SET" \
  ${BED[@]+"${BED[@]}"} --coupling-interval "${INTERVAL:-10}" --max-holds "${MAX_HOLDS:-12}" --threads 1 --no-plots \
  "$@" --out "$OUT" --json \
  >"$OUT/result.stdout.json" 2>>"$OUT/log.txt" || rc=$?
# mpirun reports 1 when its ranks stopped on SIGINT/SIGTERM (each rank exits
# 130/143 after writing its hold checkpoint): report 143, as one process does.
if [[ $rc -ne 0 ]] && tail -n 40 "$OUT/log.txt" | grep -q "rerun the same command to continue (exit 1[34]"; then rc=143; fi
echo "END rc=$rc $(date -u +%FT%TZ) load $(cut -d' ' -f1-3 /proc/loadavg)" >>"$OUT/driver.log"
exit $rc
