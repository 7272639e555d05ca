#!/usr/bin/env bash
# The acceptance tests that the CI suite leaves out (ctest label `acceptance`):
# the diagnosis seed tests of issue 14 (DiagnosisSlow.*: 10 drawn designs per
# scenario, a surrogate per seed centred where `demcal diagnose` centres, the
# DEM check on), about 80 min on 2 idle cores. Their stated rates are in the
# head comment of tests/calibration/test_diagnosis_seeds.cpp, the measured
# ones in docs/diagnosis.md. One scenario only: DEMCAL_DIAG_ONLY=name.
#   bash scripts/run_acceptance.sh            # after scripts/build.sh
set -euo pipefail
cd "$(dirname "$0")/.."
ctest --test-dir build -L acceptance --output-on-failure -j "${DEMCAL_TEST_JOBS:-1}"
