#!/usr/bin/env bash
# Bad data files give exit code 2 and a one-line message naming the file,
# the line and the column; --help exits 0 on each calibration subcommand.
set -u
DEMCAL="$1"; ROOT="$2"
TMP=$(mktemp -d); trap 'rm -rf "$TMP"' EXIT
PARAMS="$ROOT/experiments_data/parameter_sets/measured.toml"
fail=0
check() {  # name file expected-line expected-column
  local name=$1 file=$2 line=$3 col=$4
  "$DEMCAL" virtual --test free_fall --params "$PARAMS" --data "$file" >/dev/null 2>"$TMP/err"
  local rc=$?
  local msg; msg=$(cat "$TMP/err")
  if [ $rc -ne 2 ]; then echo "FAIL $name: exit $rc (want 2): $msg"; fail=1; return; fi
  case "$msg" in *"$file"*) ;; *) echo "FAIL $name: no file name in: $msg"; fail=1; return;; esac
  if [ -n "$line" ]; then case "$msg" in *":$line:"*) ;; *) echo "FAIL $name: no line $line in: $msg"; fail=1; return;; esac; fi
  if [ -n "$col" ]; then case "$msg" in *"$col"*) ;; *) echo "FAIL $name: no column $col in: $msg"; fail=1; return;; esac; fi
  echo "ok   $name: $msg"
}
printf 'pair,drop_height_m\npp,0.1\n' > "$TMP/missing_column.csv"
printf 'pair,drop_height_m,rebound_height_m\npp,0.1,0.06\npp,abc,0.05\n' > "$TMP/text_in_number.csv"
printf '# comment\npair,drop_height_m,rebound_height_m\npp,-0.1,0.05\n' > "$TMP/negative_height.csv"
printf 'pair,drop_height_m,rebound_height_m\npw,0.1,0.05\npw,0.1,0.2\n' > "$TMP/rebound_above_drop.csv"
: > "$TMP/empty.csv"
# Missing measured column is allowed for `virtual`; a missing input column is not.
printf 'pair,rebound_height_m\npp,0.05\n' > "$TMP/missing_input.csv"
check missing_input_column "$TMP/missing_input.csv" "" drop_height_m
check text_in_number "$TMP/text_in_number.csv" 3 drop_height_m
check negative_height "$TMP/negative_height.csv" 3 drop_height_m
check rebound_above_drop "$TMP/rebound_above_drop.csv" 3 rebound_height_m
check empty_file "$TMP/empty.csv" "" ""
# fit needs the measured column: missing -> exit 2 naming the file and column.
"$DEMCAL" fit --test free_fall --data "$TMP/missing_column.csv" >/dev/null 2>"$TMP/err"; rc=$?
if [ $rc -ne 2 ] || ! grep -q "missing_column.csv" "$TMP/err" || ! grep -q "rebound_height_m" "$TMP/err"; then
  echo "FAIL fit without measured column: exit $rc: $(cat "$TMP/err")"; fail=1; else echo "ok   fit missing column: $(cat "$TMP/err")"; fi
# Unknown optimizer -> exit 2.
"$DEMCAL" fit --test free_fall --data "$TMP/rebound_above_drop.csv" --optimizer newton >/dev/null 2>"$TMP/err"; rc=$?
[ $rc -eq 2 ] || { echo "FAIL bad optimizer: exit $rc"; fail=1; }
# Unknown --surrogate -> exit 2 naming the option and the allowed values.
"$DEMCAL" fit --test free_fall --data "$TMP/rebound_above_drop.csv" --surrogate spline >/dev/null 2>"$TMP/err"; rc=$?
if [ $rc -ne 2 ] || ! grep -q "surrogate" "$TMP/err" || ! grep -q "automatic, direct, rows" "$TMP/err"; then
  echo "FAIL bad surrogate: exit $rc: $(cat "$TMP/err")"; fail=1; else echo "ok   bad surrogate: $(cat "$TMP/err")"; fi
for sub in virtual fit compare synth; do
  "$DEMCAL" $sub --help >/dev/null 2>&1 || { echo "FAIL $sub --help"; fail=1; }
done
exit $fail
