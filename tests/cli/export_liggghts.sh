#!/usr/bin/env bash
# demcal export liggghts (issue 17): refusals (exit 2, one line naming the key
# and the reason, no deck written), the deck contract (in.<case> run from its
# folder writes predicted.csv with row,predicted), and the cross-code check:
# the exported free-fall and launch-ramp decks run in LIGGGHTS-PUBLIC agree
# with `demcal virtual` for the same set: rebound height within 1 %, rolling
# distance within 2 % (flat track, three ramp angles, pp and pw), and the
# rebound is near e^2 H (the linear law's restitution under gravity; 2 %).
# Skips the LIGGGHTS runs (exit 77, with a message) only when `liggghts` is
# not installed (scripts/install_deps.sh installs it).
set -u
DEMCAL="$1"; ROOT="$2"
TMP=$(mktemp -d); trap 'rm -rf "$TMP"' EXIT
PARAMS="$ROOT/experiments_data/parameter_sets/measured.toml"
PY=/usr/bin/python3
fail=0

# ---- refusals: models without a LIGGGHTS counterpart ----
refuse() {  # name key value
  local name=$1 key=$2 value=$3
  sed "s/^$key = .*/$key = $value/" "$PARAMS" > "$TMP/$name.toml"
  printf 'pair,drop_height_m\npp,0.1\n' > "$TMP/ff1.csv"
  "$DEMCAL" export liggghts --params "$TMP/$name.toml" --case free_fall --data "$TMP/ff1.csv" --out "$TMP/out_$name" \
    >/dev/null 2>"$TMP/err"
  local rc=$? msg; msg=$(cat "$TMP/err")
  if [ $rc -ne 2 ]; then echo "FAIL refuse $name: exit $rc (want 2): $msg"; fail=1; return; fi
  if [ "$(wc -l < "$TMP/err")" -ne 1 ]; then echo "FAIL refuse $name: not one line: $msg"; fail=1; return; fi
  case "$msg" in *"contact.$key"*"no LIGGGHTS counterpart"*) ;; *) echo "FAIL refuse $name: $msg"; fail=1; return;; esac
  if [ -e "$TMP/out_$name/in.free_fall" ]; then echo "FAIL refuse $name: a deck was written"; fail=1; return; fi
  echo "ok   refuse $name: $msg"
}
refuse hertz_kuwabara_kono normal_model '"hertz_kuwabara_kono"'
refuse rolling_b rolling_model '"B"'
# Hertz-Tsuji: exported for the drop (checked in LIGGGHTS below), refused for
# the launch ramp (LIGGGHTS hertz fixes its own tangential spring).
sed 's/^normal_model = .*/normal_model = "hertz_tsuji"/' "$PARAMS" > "$TMP/hertz_tsuji.toml"
mkdir -p "$TMP/ramp1"; printf 'pair,ramp_angle_deg,release_height_m\npp,20,0.003\n' > "$TMP/ramp1/launch_ramp.csv"
"$DEMCAL" export liggghts --params "$TMP/hertz_tsuji.toml" --case launch_ramp --data "$TMP/ramp1/launch_ramp.csv" \
  --out "$TMP/out_ht_ramp" >/dev/null 2>"$TMP/err"
rc=$?; msg=$(cat "$TMP/err")
if [ $rc -eq 2 ] && [ "$(wc -l < "$TMP/err")" -eq 1 ] && [[ "$msg" == *"contact.normal_model"*"tangential"* ]] &&
   [ ! -e "$TMP/out_ht_ramp/in.launch_ramp" ]; then echo "ok   refuse hertz_tsuji launch_ramp: $msg"
else echo "FAIL refuse hertz_tsuji launch_ramp: exit $rc: $msg"; fail=1; fi
"$DEMCAL" export liggghts --params "$PARAMS" --case drum --out "$TMP/x" >/dev/null 2>"$TMP/err"
[ $? -eq 2 ] && grep -q -- "--case" "$TMP/err" && echo "ok   unknown case: $(cat "$TMP/err")" || { echo "FAIL unknown case: $(cat "$TMP/err")"; fail=1; }
"$DEMCAL" export liggghts --params "$PARAMS" --case free_fall --out "$TMP/x" >/dev/null 2>"$TMP/err"
[ $? -eq 2 ] && grep -q -- "--data" "$TMP/err" && echo "ok   missing --data: $(cat "$TMP/err")" || { echo "FAIL missing --data: $(cat "$TMP/err")"; fail=1; }
"$DEMCAL" export --help >/dev/null 2>&1 || { echo "FAIL export --help"; fail=1; }

# ---- decks: free fall (3 drops) and launch ramp (flat and V-groove) ----
printf 'pair,drop_height_m\npp,0.05\npw,0.30\npp,0.80\n' > "$TMP/free_fall.csv"
mkdir -p "$TMP/ramp_groove" "$TMP/ramp_flat"
# Release heights of a few mm keep the rolls short (0.1-0.3 m).
printf 'pair,ramp_angle_deg,release_height_m\npp,20,0.003\npw,35,0.004\n' > "$TMP/ramp_groove/launch_ramp.csv"
printf '[ramp]\nv_groove_half_angle_deg = 45.0\n' > "$TMP/ramp_groove/dataset.toml"
printf 'pair,ramp_angle_deg,release_height_m\npp,20,0.003\npw,30,0.003\npp,40,0.002\n' > "$TMP/ramp_flat/launch_ramp.csv"
printf '[ramp]\nv_groove_half_angle_deg = 90.0\n' > "$TMP/ramp_flat/dataset.toml"
export_case() {  # case data outdir
  if ! "$DEMCAL" export liggghts --params "$PARAMS" --case "$1" --data "$2" --out "$3" --json >"$3.json" 2>"$TMP/err"; then
    echo "FAIL export $1: $(cat "$TMP/err")"; fail=1; return 1
  fi
  [ -f "$3/in.$1" ] && [ -f "$3/README.md" ] || { echo "FAIL export $1: no in.$1 or README.md"; fail=1; return 1; }
  grep -q "mpirun -np N liggghts -in in.$1" "$3/README.md" || { echo "FAIL export $1: README lacks the run line"; fail=1; }
  echo "ok   export $1 -> $3"
}
export_case free_fall "$TMP/free_fall.csv" "$TMP/deck_ff"
PARAMS_MAIN="$PARAMS"; PARAMS="$TMP/hertz_tsuji.toml"
export_case free_fall "$TMP/free_fall.csv" "$TMP/deck_ff_ht"
grep -q "^pair_style gran model hertz .* limitForce on" "$TMP/deck_ff_ht/free_fall_row.liggghts" ||
  { echo "FAIL hertz_tsuji deck: no model hertz with limitForce on"; fail=1; }
PARAMS="$PARAMS_MAIN"
export_case launch_ramp "$TMP/ramp_groove/launch_ramp.csv" "$TMP/deck_groove"
export_case launch_ramp "$TMP/ramp_flat/launch_ramp.csv" "$TMP/deck_flat"
grep -q "mesh/surface file" "$TMP/deck_groove/launch_ramp_row.liggghts" || { echo "FAIL ramp deck has no mesh/surface"; fail=1; }
[ -f "$TMP/deck_groove/meshes/launch_ramp_row1.stl" ] || { echo "FAIL ramp STL missing"; fail=1; }
# A V-groove deck carries the mu_r / cos(b) mapping and says it is not verified (docs/export.md).
grep -q "coefficientRollingFriction = mu_r / cos" "$TMP/deck_groove/in.launch_ramp" &&
  grep -q "NOT verified" "$TMP/deck_groove/in.launch_ramp" || { echo "FAIL groove deck lacks its notes"; fail=1; }

# Spouted-bed fill deck (export only; the 400 g run is scripts/liggghts_bed_fill_check.sh).
if "$DEMCAL" export liggghts --params "$PARAMS" --case spouted_bed_fill --particles 200 --out "$TMP/deck_bed" \
    >/dev/null 2>"$TMP/err"; then
  d="$TMP/deck_bed"; ok=1
  grep -q "^processors \* \* 1" "$d/in.spouted_bed_fill" || ok=0
  grep -q "^fix vessel all mesh/surface file meshes/vessel.stl type 2" "$d/in.spouted_bed_fill" || ok=0
  grep -q "^read_data bed_particles.data" "$d/in.spouted_bed_fill" || ok=0
  grep -q "^200 atoms" "$d/bed_particles.data" || ok=0
  grep -q "mpirun -np N liggghts -in in.spouted_bed_fill" "$d/README.md" || ok=0
  [ -s "$d/meshes/vessel.stl" ] || ok=0
  [ $ok -eq 1 ] && echo "ok   export spouted_bed_fill (processors, vessel mesh, particles, README)" ||
    { echo "FAIL spouted_bed_fill deck incomplete"; fail=1; }
else
  echo "FAIL export spouted_bed_fill: $(cat "$TMP/err")"; fail=1
fi

if ! command -v liggghts >/dev/null 2>&1; then
  echo "SKIP cross-code runs: liggghts not found (Debian package liggghts; scripts/install_deps.sh installs it)"
  [ $fail -eq 0 ] && exit 77 || exit 1
fi

# ---- cross-code: run the decks in LIGGGHTS and demcal virtual on the same rows ----
run_deck() {  # dir case
  ( cd "$1" && timeout 120 liggghts -in "in.$2" -echo none -log none > liggghts.out 2>&1 ) ||
    { echo "FAIL liggghts $2 in $1: $(tail -3 "$1/liggghts.out")"; fail=1; return 1; }
  [ -f "$1/predicted.csv" ] || { echo "FAIL no predicted.csv in $1"; fail=1; return 1; }
}
compare() {  # test data deck tol_rel [params]
  local params=${5:-$PARAMS}
  "$DEMCAL" virtual --test "$1" --params "$params" --data "$2" --json > "$TMP/virtual.json" 2>/dev/null ||
    { echo "FAIL demcal virtual $1 $2"; fail=1; return; }
  $PY - "$TMP/virtual.json" "$3/predicted.csv" "$4" "$1" "$params" <<'PYEOF' || fail=1
import csv, json, sys, tomllib
virt = json.load(open(sys.argv[1]))["rows"]
rows = list(csv.DictReader(open(sys.argv[2])))
tol, test = float(sys.argv[3]), sys.argv[4]
params = tomllib.load(open(sys.argv[5], "rb"))
assert rows and list(rows[0].keys()) == ["row", "predicted"], "predicted.csv columns must be row,predicted"
bad = 0
if len(rows) != len(virt):
    print(f"FAIL {test}: {len(rows)} LIGGGHTS rows, {len(virt)} demcal rows"); sys.exit(1)
for r in rows:
    i = int(r["row"]); v = virt[i - 1]
    lig, dem = float(r["predicted"]), v["predicted"]
    rel = (lig - dem) / dem
    ok = abs(rel) <= tol
    extra = ""
    if test == "free_fall":
        e = params[v["pair"]]["restitution"]
        ratio = dem / (e * e * v["drop_height_m"])
        extra = f" demcal/(e^2 H) = {ratio:.4f}"
        if abs(ratio - 1) > 0.02: ok = False; extra += " (want within 2 %)"
    print(f"{'ok  ' if ok else 'FAIL'} {test} ({params['contact']['normal_model']}) row {i} {v['pair']}: LIGGGHTS {lig:.6g} m, demcal {dem:.6g} m, "
          f"difference {100*rel:+.3g} % (tolerance {100*tol:.0f} %){extra}")
    bad += not ok
sys.exit(1 if bad else 0)
PYEOF
}
if run_deck "$TMP/deck_ff" free_fall; then compare free_fall "$TMP/free_fall.csv" "$TMP/deck_ff" 0.01; fi
if run_deck "$TMP/deck_ff_ht" free_fall; then
  compare free_fall "$TMP/free_fall.csv" "$TMP/deck_ff_ht" 0.01 "$TMP/hertz_tsuji.toml"
fi
if run_deck "$TMP/deck_flat" launch_ramp; then compare launch_ramp "$TMP/ramp_flat/launch_ramp.csv" "$TMP/deck_flat" 0.02; fi
exit $fail
