#!/usr/bin/env bash
# demcal export liggghts --match-demcal (issue 17, docs/export.md "Fitted
# decks"): where a convention difference keeps the mapped launch-ramp deck
# from rolling demcal's distance in LIGGGHTS (V-groove: the Cundall-Strack
# Coulomb test; rolling model C: the joint), the deck's
# coefficientRollingFriction is fitted by LIGGGHTS runs. Checked here, each
# against an independent rerun of the final deck in LIGGGHTS and an
# independent `demcal virtual` run of the same rows:
#  - model C, flat track, one coefficient per pair: every row within 2 %;
#  - model A, 45 deg V-groove, one coefficient per row: every row within 2 %;
#    one per pair: better than the mapping, and the deck states its largest
#    difference truthfully (it does not reach 2 % over 20-35 deg: docs/export.md);
#  - model C, 45 deg V-groove, one per row: every row within 2 %;
#  - the deck says which coefficient changed, from what to what, and why.
# Skips (exit 77) only when `liggghts` is not installed.
set -u
DEMCAL="$1"; ROOT="$2"
TMP=$(mktemp -d); trap 'rm -rf "$TMP"' EXIT
PARAMS="$ROOT/experiments_data/parameter_sets/measured.toml"
PY=/usr/bin/python3
fail=0

# Refusals that need no LIGGGHTS: --match-demcal on another case, an unknown mode.
printf 'pair,drop_height_m\npp,0.1\n' > "$TMP/ff.csv"
"$DEMCAL" export liggghts --params "$PARAMS" --case free_fall --data "$TMP/ff.csv" --out "$TMP/x" --match-demcal pair \
  >/dev/null 2>"$TMP/err"
[ $? -eq 2 ] && grep -q -- "--match-demcal" "$TMP/err" && echo "ok   --match-demcal on free_fall refused: $(cat "$TMP/err")" ||
  { echo "FAIL --match-demcal on free_fall: $(cat "$TMP/err")"; fail=1; }
mkdir -p "$TMP/d"; printf 'pair,ramp_angle_deg,release_height_m\npp,20,0.003\n' > "$TMP/d/launch_ramp.csv"
"$DEMCAL" export liggghts --params "$PARAMS" --case launch_ramp --data "$TMP/d/launch_ramp.csv" --out "$TMP/x" \
  --match-demcal all >/dev/null 2>"$TMP/err"
[ $? -eq 2 ] && grep -q "pair" "$TMP/err" && echo "ok   unknown mode refused: $(cat "$TMP/err")" ||
  { echo "FAIL unknown mode: $(cat "$TMP/err")"; fail=1; }

if ! command -v liggghts >/dev/null 2>&1; then
  echo "SKIP LIGGGHTS fits: liggghts not found (Debian package liggghts; scripts/install_deps.sh installs it)"
  [ $fail -eq 0 ] && exit 77 || exit 1
fi

sed 's/^rolling_model = "A"/rolling_model = "C"/' "$PARAMS" > "$TMP/model_c.toml"
mkdir -p "$TMP/flat" "$TMP/groove"
printf '[ramp]\nv_groove_half_angle_deg = 90.0\n' > "$TMP/flat/dataset.toml"
printf '[ramp]\nv_groove_half_angle_deg = 45.0\n' > "$TMP/groove/dataset.toml"
# Three ramp angles, both pairs; release heights of a few mm keep the rolls short.
printf 'pair,ramp_angle_deg,release_height_m\npp,20,0.003\npp,35,0.003\npw,30,0.003\n' > "$TMP/flat/launch_ramp.csv"
printf 'pair,ramp_angle_deg,release_height_m\npp,20,0.003\npp,35,0.003\npw,35,0.004\n' > "$TMP/groove/launch_ramp.csv"

# fit NAME PARAMS DATA MODE WANT  (WANT = within: every row within 2 %; honest: better than the mapping, stated truthfully)
fit() {
  local name=$1 params=$2 data=$3 mode=$4 want=$5 out="$TMP/deck_$1"
  if ! "$DEMCAL" export liggghts --params "$params" --case launch_ramp --data "$data" --out "$out" \
      --match-demcal "$mode" --json > "$out.json" 2> "$out.err"; then
    echo "FAIL $name: export --match-demcal $mode: $(tail -2 "$out.err")"; fail=1; return
  fi
  grep -q "match-demcal (mode $mode): coefficientRollingFriction is FITTED" "$out/in.launch_ramp" &&
    grep -q "changed from" "$out/in.launch_ramp" && grep -q "# - why: " "$out/in.launch_ramp" && grep -q "changed from" "$out/README.md" ||
    { echo "FAIL $name: the deck or README does not say what was fitted, from what to what, and why"; fail=1; }
  # Independent checks: rerun the final deck in LIGGGHTS, rerun demcal virtual.
  rm -f "$out/predicted.csv"
  ( cd "$out" && timeout 300 liggghts -in in.launch_ramp -echo none -log none > rerun.out 2>&1 ) ||
    { echo "FAIL $name: liggghts rerun: $(tail -3 "$out/rerun.out")"; fail=1; return; }
  "$DEMCAL" virtual --test launch_ramp --params "$params" --data "$data" --json > "$out.virtual.json" 2>/dev/null ||
    { echo "FAIL $name: demcal virtual"; fail=1; return; }
  $PY - "$name" "$out.json" "$out.virtual.json" "$out/predicted.csv" "$want" <<'PYEOF' || fail=1
import csv, json, sys
name, want = sys.argv[1], sys.argv[5]
m = json.load(open(sys.argv[2]))["match_demcal"]
virt = json.load(open(sys.argv[3]))["rows"]
lig = {int(r["row"]): float(r["predicted"]) for r in csv.DictReader(open(sys.argv[4]))}
bad = 0
worst = worst_mapped = 0.0
for i, v in enumerate(virt, start=1):
    dem, l = v["predicted"], lig[i]
    mr = m["rows"][i - 1]
    rel = l / dem - 1
    rel_mapped = mr["liggghts_mapped_m"] / dem - 1
    worst, worst_mapped = max(worst, abs(rel)), max(worst_mapped, abs(rel_mapped))
    print(f"     {name} row {i} {v['pair']} {v['ramp_angle_deg']:g} deg: demcal {dem:.6g} m, LIGGGHTS fitted {l:.6g} m "
          f"({100*rel:+.2f} %), mapped {100*rel_mapped:+.2f} %; coefficientRollingFriction "
          f"{mr['coefficient_mapped']:.5g} -> {mr['coefficient_fitted']:.5g}")
    if abs(mr["demcal_m"] / dem - 1) > 1e-12:
        print(f"FAIL {name} row {i}: the fit's demcal distance {mr['demcal_m']} is not demcal virtual's {dem}"); bad += 1
    if abs(mr["liggghts_fitted_m"] / l - 1) > 1e-9:
        print(f"FAIL {name} row {i}: the fit reports {mr['liggghts_fitted_m']}, the rerun of its deck gives {l}"); bad += 1
if want == "within" and worst > 0.02:
    print(f"FAIL {name}: largest difference {100*worst:.2f} % (tolerance 2 %)"); bad += 1
if want == "honest":
    if not worst < worst_mapped:
        print(f"FAIL {name}: fitted {100*worst:.2f} % not better than mapped {100*worst_mapped:.2f} %"); bad += 1
    if abs(m["max_abs_rel_diff"] - worst) > 1e-9:
        print(f"FAIL {name}: stated largest difference {m['max_abs_rel_diff']} is not the rerun's {worst}"); bad += 1
if not bad:
    print(f"ok   {name} ({m['mode']}, {m['liggghts_runs']} LIGGGHTS runs): largest difference {100*worst:.2f} % "
          f"(mapped {100*worst_mapped:.2f} %){' (tolerance 2 %)' if want == 'within' else ' (stated truthfully)'}")
sys.exit(1 if bad else 0)
PYEOF
}
fit flat_model_c_pair "$TMP/model_c.toml" "$TMP/flat/launch_ramp.csv" pair within
fit groove_model_a_row "$PARAMS" "$TMP/groove/launch_ramp.csv" row within
fit groove_model_a_pair "$PARAMS" "$TMP/groove/launch_ramp.csv" pair honest
fit groove_model_c_row "$TMP/model_c.toml" "$TMP/groove/launch_ramp.csv" row within
exit $fail
