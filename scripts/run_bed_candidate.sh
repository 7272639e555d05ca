#!/usr/bin/env bash
# One U_ms holds study of a bed-diagnosis candidate (issue 13 point 3,
# experiments_data/spouted_bed/bed_diagnosis.toml): the baseline or one
# catalog candidate at one load and scale, over 2 MPI ranks of one thread
# (scripts/run_holds_study.sh: resumable, rerun to continue). Add the
# finished folder to the manifest as a [[study]] and run `demcal diagnose-bed`.
#
#   scripts/run_bed_candidate.sh CANDIDATE LOAD_G quick|full OUT_DIR [extra demcal spout options]
#   scripts/run_bed_candidate.sh turbulence 400 quick /work/runs/cand_turbulence_400g_quick
#
# Candidates and what each runs (docs/validation.md "Bed-level diagnosis"):
#   baseline                 the shipped model and measured set
#   turbulence               --turbulence k_epsilon (standard k-epsilon, no particle modulation)
#   turbulence_dispersed     --turbulence k_epsilon_dispersed (the reference paper's dispersed
#                            k-epsilon: the particles drain k and epsilon; docs/cfd.md section 8)
#   drag_high_voidage        --drag-law di_felice (DRAG=beetstra|koch_hill for another)
#   packed_bed_drag          --packed-bed-path (about 2.2x the baseline's cost)
#   grid                     --packed-bed-path --cell-size-m 6.76e-3 (the frozen-bed GCI's pick)
#   wall_friction            --params candidates/measured_pw_static_friction_plus2sd.toml
#   rolling_friction         --params candidates/measured_rolling_friction_plus2sd.toml
#   venturi_cone_dimensions  --geometry candidates/geometry_throat_20mm.toml
#   velocity_reference_section --geometry candidates/geometry_inlet_24p30mm.toml (the assumed
#                            Venturi inlet, to which every U is referred, at 1 in Schedule 80)
#   literature_set           --params parameter_sets/literature_xiao2017.toml (issue 12: the
#                            literature coefficients against the measured ones; a declared
#                            candidate in bed_diagnosis.toml)
# Quick studies use coupling interval 8 (the quick default), full ones 10.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
[[ $# -ge 4 ]] || { echo "usage: scripts/run_bed_candidate.sh CANDIDATE LOAD_G quick|full OUT_DIR [extra options]" >&2; exit 2; }
CAND=$1; LOAD=$2; SCALE=$3; OUT=$4; shift 4
C=$ROOT/experiments_data/spouted_bed/candidates
SET=$ROOT/experiments_data/parameter_sets/measured.toml
ARGS=()
case $CAND in
  baseline) ;;
  turbulence) ARGS=(--turbulence k_epsilon) ;;
  turbulence_dispersed) ARGS=(--turbulence k_epsilon_dispersed) ;;
  drag_high_voidage) ARGS=(--drag-law "${DRAG:-di_felice}") ;;
  packed_bed_drag) ARGS=(--packed-bed-path) ;;
  grid) ARGS=(--packed-bed-path --cell-size-m 6.76e-3) ;;
  wall_friction) SET=$C/measured_pw_static_friction_plus2sd.toml ;;
  rolling_friction) SET=$C/measured_rolling_friction_plus2sd.toml ;;
  venturi_cone_dimensions) ARGS=(--geometry "$C/geometry_throat_20mm.toml") ;;
  velocity_reference_section) ARGS=(--geometry "$C/geometry_inlet_24p30mm.toml") ;;
  literature_set) SET=$ROOT/experiments_data/parameter_sets/literature_xiao2017.toml ;;
  *) echo "run_bed_candidate.sh: unknown candidate '$CAND' (see the header)" >&2; exit 2 ;;
esac
case $SCALE in
  quick) ARGS+=(--quick); export INTERVAL=${INTERVAL:-8} ;;
  full) export INTERVAL=${INTERVAL:-10} ;;
  *) echo "run_bed_candidate.sh: scale '$SCALE' must be quick or full" >&2; exit 2 ;;
esac
exec "$ROOT/scripts/run_holds_study.sh" "$LOAD" "$SET" "$OUT" "${ARGS[@]}" "$@"
