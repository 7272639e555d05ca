#!/usr/bin/env bash
# The main job on the shipped data (experiments_data/synthetic: 50 trials per
# test and pair, made by scripts/make_synthetic_data.sh):
#   1. the three virtual bench tests for the shipped "measured" parameter set;
#   2. fits of restitution, static friction and rolling friction (Ceres, with
#      95 % intervals) to the drop, slide and roll data;
#   2b. the real measured golf-ball bounce trains (experiments_data/real/bounce_golf):
#      least squares, Huber loss, and least squares without the most-flagged row;
#   3. the measured and literature parameter sets compared on the data;
#   4. the discrepancy diagnosis of each test (residual plots in out/diagnose_*);
#   5. the conical spouted bed, 400 g, QUICK reduced bed, the SHORT holds
#      design (`demcal spout --protocol holds --quick`, docs/spouted_bed.md
#      section 9): a developed spout, then DEMCAL_MAIN_JOB_SPOUT_HOLDS (default 2)
#      holds of shortened windows (the bracket 19 / 8 m/s: U_ms inside or
#      outside it per criterion, NOT the 95 % interval of a full study); about
#      1.5 s simulated, some 6 min on 2 idle cores with the fill) with the
#      fitted parameter set (out/fitted_set.toml: the base set with the six
#      fitted coefficients; the base measured set if that cannot be written);
#      a rerun with the same set reuses the fill (bed_checkpoint.h5), never the
#      holds; skipped with DEMCAL_MAIN_JOB_SKIP_SPOUT=1;
#   6. the bed-level diagnosis of the shipped U_ms studies (`demcal
#      diagnose-bed`, experiments_data/spouted_bed/bed_diagnosis.toml: the
#      deviation from the measured U_ms per load with its interval, the
#      candidates' verdicts; out/diagnose_bed.{json,md});
# and writes out/report.md with the figures. A failed spout run still gets the
# report (which says so); the script then exits with the spout's status.
set -euo pipefail
cd "$(dirname "$0")/.."
DEMCAL=${DEMCAL:-build/demcal}
PARAMS=experiments_data/parameter_sets/measured.toml
LIT=experiments_data/parameter_sets/literature_xiao2017.toml
DATA=experiments_data/synthetic
mkdir -p out
# ---- bench part: the steps below are independent of each other (the golf
# fit without the flagged row needs the golf fit: one step), so they run
# DEMCAL_MAIN_JOB_JOBS at a time (default 2), each with THREADS OpenMP
# threads (default: cores / jobs, at least 1), the longest first, so both
# cores stay busy to the end (one step at a time with 2 threads leaves a core
# idle in each step's serial parts: Ceres, the plots, start-up, the last rows
# of a parallel loop). Outputs, names and contents as before; the console
# summary is printed in the old order once all have ended.
JOBS=${DEMCAL_MAIN_JOB_JOBS:-2}
NPROC=$(nproc 2> /dev/null || echo 2)
THREADS=${DEMCAL_MAIN_JOB_THREADS:-$((NPROC / JOBS > 0 ? NPROC / JOBS : 1))}
STEP_STATUS=$(mktemp -d)
trap 'rm -rf "$STEP_STATUS"' EXIT
STEPS=()
start_step() {  # start_step NAME FUNCTION ARGS...: in the background, at most JOBS at once
  local name=$1
  shift
  while (($(jobs -rp | wc -l) >= JOBS)); do wait -n || true; done
  echo "== start: $name =="
  ( "$@" && rc=0 || rc=$?; echo "$rc" > "$STEP_STATUS/${name// /_}" ) &
  STEPS+=("$name")
}
finish_steps() {  # wait for all; a failed step fails the job (after every step has ended)
  wait
  local failed=0 name rc
  for name in "${STEPS[@]}"; do
    rc=$(cat "$STEP_STATUS/${name// /_}" 2> /dev/null || echo 1)
    if [[ $rc != 0 ]]; then
      echo "main job: step '$name' failed (exit $rc; see its log in out/)" >&2
      failed=1
    fi
  done
  STEPS=()
  return $failed
}
virtual_step() {
  "$DEMCAL" virtual --test "$1" --params "$PARAMS" --data "$DATA/$1.csv" --threads "$THREADS" --json \
    > "out/virtual_$1.json" 2> "out/virtual_$1.log"
}
fit_step() {
  "$DEMCAL" fit --test "$1" --params "$PARAMS" --data "$DATA/$1.csv" --out "out/fitted_$1.toml" --threads "$THREADS" \
    --json > "out/fit_$1.json" 2> "out/fit_$1.log"
}
# Real measured data: golf-ball bounce trains (experiments_data/real/bounce_golf):
# least squares, Huber, and least squares without the most-flagged row.
GOLF=experiments_data/real/bounce_golf
golf_fits_step() {
  # (set -e does not act inside a function run as `f && ...`: each command says `|| return`)
  "$DEMCAL" fit --test free_fall --params "$PARAMS" --data "$GOLF" --threads "$THREADS" --json > out/fit_golf.json \
    2> out/fit_golf.log || return
  "$DEMCAL" fit --test free_fall --params "$PARAMS" --data "$GOLF" --loss huber --threads "$THREADS" --json \
    > out/fit_golf_huber.json 2> out/fit_golf_huber.log || return
  local slip_line
  slip_line=$(/usr/bin/python3 -c "import json; o = json.load(open('out/fit_golf.json'))['outliers']; print(o[0]['line'] if o else '')") ||
    return
  if [[ -n "$slip_line" ]]; then
    mkdir -p out/golf_without_slip
    awk -v n="$slip_line" 'NR != n' "$GOLF/free_fall.csv" > out/golf_without_slip/free_fall.csv || return
    cp "$GOLF/dataset.toml" out/golf_without_slip/ || return
    "$DEMCAL" fit --test free_fall --params "$PARAMS" --data out/golf_without_slip --threads "$THREADS" --json \
      2> out/fit_golf_without_slip.log |
      /usr/bin/python3 -c "import json, sys; j = json.load(sys.stdin); j['dropped_line'] = $slip_line; print(json.dumps(j))" \
        > out/fit_golf_without_slip.json
  fi
}
diagnose_golf_step() {
  "$DEMCAL" diagnose --test free_fall --params "$PARAMS" --data "$GOLF" --out-dir out/diagnose_golf --threads "$THREADS" \
    --json > out/diagnose_golf.json 2> out/diagnose_golf.log || true
}
compare_step() {
  "$DEMCAL" compare --sets "$PARAMS,$LIT" --data "$DATA" --threads "$THREADS" --json > out/compare.json 2> out/compare.log
}
diagnose_step() {
  "$DEMCAL" diagnose --test "$1" --data "$DATA/$1.csv" --out-dir "out/diagnose_$1" --threads "$THREADS" --json \
    > "out/diagnose_$1.json" 2> "out/diagnose_$1.log"
}
echo "== bench part: $JOBS steps at a time, $THREADS thread(s) each =="
# Longest first (CPU seconds per step, session 9: docs/performance.md "Session 9").
start_step "diagnose launch_ramp" diagnose_step launch_ramp
start_step "diagnose inclined_plane" diagnose_step inclined_plane
start_step "fit launch_ramp" fit_step launch_ramp
start_step "fit inclined_plane" fit_step inclined_plane
start_step "compare measured vs literature" compare_step
start_step "diagnose free_fall" diagnose_step free_fall
start_step "diagnose real golf-ball bounce trains" diagnose_golf_step
for t in inclined_plane launch_ramp; do start_step "virtual $t" virtual_step "$t"; done
start_step "fit free_fall" fit_step free_fall
start_step "virtual free_fall" virtual_step free_fall
start_step "fit real golf-ball bounce trains" golf_fits_step
BENCH_RC=0
finish_steps || BENCH_RC=1
for t in free_fall inclined_plane launch_ramp; do
  echo "== fit $t =="
  grep -E "^\s+(pp|pw)\." "out/fit_$t.log" || true
done
echo "== fit real golf-ball bounce trains ($GOLF) =="
grep -E "^\s+(pw)\.|outliers|:[0-9]+: measured" out/fit_golf.log || true
(( BENCH_RC == 0 )) || exit 1
# One set with all six fitted coefficients (each `demcal fit` writes the base
# set with only its own test's coefficients replaced): the spouted bed uses it.
echo "== fitted parameter set (all three fits) =="
if /usr/bin/python3 scripts/main_job_report.py --write-fitted-set out "$PARAMS" out/fitted_set.toml > out/fitted_set.log 2>&1; then
  SPOUT_PARAMS=out/fitted_set.toml
  SPOUT_PARAMS_KIND=fitted
else
  rm -f out/fitted_set.toml
  echo "could not write out/fitted_set.toml; the spouted bed uses $PARAMS" >> out/fitted_set.log
  SPOUT_PARAMS=$PARAMS
  SPOUT_PARAMS_KIND=measured
fi
cat out/fitted_set.log
echo "== compare measured vs literature =="
tail -n 12 out/compare.log || true
SPOUT_OUT=out/spout_400g_quick
SPOUT_RC=0
if [[ "${DEMCAL_MAIN_JOB_SKIP_SPOUT:-0}" == "1" ]]; then
  echo "== spout 400 g QUICK: skipped (DEMCAL_MAIN_JOB_SKIP_SPOUT=1) =="
  printf '{"status": "skipped", "reason": "DEMCAL_MAIN_JOB_SKIP_SPOUT=1", "params": "%s", "params_kind": "%s"}\n' \
    "$SPOUT_PARAMS" "$SPOUT_PARAMS_KIND" > out/spout_400g_quick.status.json
else
  HOLDS=${DEMCAL_MAIN_JOB_SPOUT_HOLDS:-2}
  echo "== spout 400 g QUICK, short holds design ($HOLDS holds; a bracket, not the full study) with $SPOUT_PARAMS ($SPOUT_PARAMS_KIND) =="
  # No stale study may stand in for this one: the holds, start states and
  # results go; the fill stays only when it was made with the same set.
  mkdir -p "$SPOUT_OUT"
  # A fill written by a demcal before 2026-12-20 (HDF5 superblock version 0,
  # no metadata checksums, byte 8 of the file) is refused by the reader: fill again.
  sb_version=$(od -An -tu1 -j8 -N1 "$SPOUT_OUT/bed_checkpoint.h5" 2>/dev/null | tr -d ' ' || true)
  if ! cmp -s "$SPOUT_PARAMS" "$SPOUT_OUT/fill_params.toml" 2>/dev/null || [[ "${sb_version:-0}" -lt 2 ]]; then
    rm -f "$SPOUT_OUT"/bed_checkpoint.h5 "$SPOUT_OUT"/bed_fill.json
  fi
  rm -rf "$SPOUT_OUT"/holds "$SPOUT_OUT"/start
  rm -f "$SPOUT_OUT"/{result.json,holds.csv,p_spouting.png,curve.csv,series.csv,plane_solid_fraction.csv,curve.png,solid_fraction_plane.png}
  # Shortened holds (section 9 "short design"): develop 0.3 s at 19 m/s, one
  # start state, settle 0.2 s, a window of 4 assumed periods of 0.1 s, no
  # extension blocks: 0.3 + HOLDS x 0.6 s simulated.
  "$DEMCAL" spout --protocol holds --quick --load-g 400 --params "$SPOUT_PARAMS" --max-holds "$HOLDS" \
    --develop-time 0.3 --start-states 1 --hold-settle 0.2 --hold-blocks 4 --hold-extension-blocks 0 \
    --out "$SPOUT_OUT" --json > out/spout_400g_quick.json 2> out/spout_400g_quick.log || SPOUT_RC=$?
  [[ -f "$SPOUT_OUT/bed_checkpoint.h5" ]] && cp "$SPOUT_PARAMS" "$SPOUT_OUT/fill_params.toml"
  if [[ $SPOUT_RC -eq 0 ]]; then status=ok; else status=failed; fi
  printf '{"status": "%s", "rc": %d, "params": "%s", "params_kind": "%s", "out_dir": "%s", "log": "out/spout_400g_quick.log"}\n' \
    "$status" "$SPOUT_RC" "$SPOUT_PARAMS" "$SPOUT_PARAMS_KIND" "$SPOUT_OUT" > out/spout_400g_quick.status.json
  tail -n 6 out/spout_400g_quick.log || true
  [[ $SPOUT_RC -eq 0 ]] || echo "demcal spout FAILED (exit $SPOUT_RC): see out/spout_400g_quick.log" >&2
fi
# The bed-level diagnosis (issue 13) of the shipped U_ms studies (the holds
# studies of docs/validation_data, listed in the manifest): seconds, no
# simulation; a failure here does not fail the job.
echo "== bed-level diagnosis of the shipped U_ms studies (demcal diagnose-bed) =="
if "$DEMCAL" diagnose-bed --out out/diagnose_bed.json --markdown out/diagnose_bed.md 2> out/diagnose_bed.log; then
  grep -E "^  (baseline|full scale|quick scale|quick - full)" out/diagnose_bed.log || true
else
  echo "demcal diagnose-bed failed (exit $?): see out/diagnose_bed.log" >&2
fi
/usr/bin/python3 scripts/main_job_report.py out > out/report.md
echo "== wrote out/report.md =="
cat out/report.md
# ---- HTML report (demcal report, issue 15a): out/report.html, figures embedded; a failure here does not fail the job
if "$DEMCAL" report out --out out/report.html 2> out/report_html.log; then
  echo "== wrote out/report.html (open it in a browser) =="
else
  echo "demcal report failed (exit $?): see out/report_html.log; out/report.md stands" >&2
fi
exit "$SPOUT_RC"
