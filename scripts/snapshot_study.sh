#!/usr/bin/env bash
# Copies a finished U_ms holds study's records into the repository
# (docs/validation_data/NAME/: result.json, holds.csv, start.json,
# bed_fill.json when there is one, and p_spouting.png drawn by
# scripts/plot_spout_holds.py), so that `demcal diagnose-bed` and the docs
# can cite it after the machine-local run folder is gone. Then add it to
# experiments_data/spouted_bed/bed_diagnosis.toml as a [[study]].
#
#   scripts/snapshot_study.sh STUDY_DIR NAME
#   scripts/snapshot_study.sh /work/runs/study_200g_quick holds_200g_quick_s14
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
[[ $# -eq 2 ]] || { echo "usage: scripts/snapshot_study.sh STUDY_DIR NAME" >&2; exit 2; }
[[ $2 =~ ^[A-Za-z0-9_.-]+$ ]] || { echo "snapshot_study.sh: NAME '$2' must be a plain folder name" >&2; exit 2; }
SRC=$1; DEST=$ROOT/docs/validation_data/$2
[[ -f $SRC/result.json && -f $SRC/holds.csv ]] || { echo "snapshot_study.sh: $SRC has no result.json and holds.csv (not a finished holds study)" >&2; exit 2; }
/usr/bin/python3 -c "
import json, sys
r = json.load(open(sys.argv[1]))
if r.get('protocol') != 'holds' or not r.get('complete'):
    sys.exit('snapshot_study.sh: ' + sys.argv[1] + ': not a complete holds study (protocol holds, complete true)')" "$SRC/result.json" || exit 2
mkdir -p "$DEST"
cp "$SRC/result.json" "$SRC/holds.csv" "$DEST/"
[[ -f $SRC/start/start.json ]] && cp "$SRC/start/start.json" "$DEST/"
[[ -f $SRC/bed_fill.json ]] && cp "$SRC/bed_fill.json" "$DEST/"
/usr/bin/python3 "$ROOT/scripts/plot_spout_holds.py" "$DEST" > "$DEST/plot.log" 2>&1 || echo "snapshot_study.sh: the plot failed (see $DEST/plot.log); the records are copied" >&2
[[ -f $DEST/p_spouting.png ]] && rm -f "$DEST/plot.log"
echo "snapshot_study.sh: $SRC -> $DEST ($(ls "$DEST" | tr '\n' ' '))"
