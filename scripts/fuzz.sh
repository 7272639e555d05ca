#!/usr/bin/env bash
# libFuzzer runs of demcal's input readers (issue 15): builds the targets in
# fuzz/ with clang, AddressSanitizer and UndefinedBehaviorSanitizer into
# build-fuzz/, then runs each for FUZZ_SECONDS (default 60) from the seed
# corpus in fuzz/corpus/<target>/ (new inputs go to build-fuzz/corpus/<target>,
# not the repository). A crash, a sanitizer report, or a reader throwing
# anything but demcal::InputError stops the target and leaves the input as
# build-fuzz/crash-*; the script then exits 1.
#   bash scripts/fuzz.sh                    # all targets, 60 s each
#   FUZZ_SECONDS=600 bash scripts/fuzz.sh fuzz_parameter_set
# Needs clang (Debian `clang`: bash scripts/install_deps.sh --fuzz).
set -euo pipefail
cd "$(dirname "$0")/.."
command -v clang++ > /dev/null || { echo "fuzz.sh: clang++ not found (bash scripts/install_deps.sh --fuzz)" >&2; exit 2; }
SECONDS_EACH=${FUZZ_SECONDS:-60}
TARGETS=("$@")
[ ${#TARGETS[@]} -gt 0 ] || TARGETS=(fuzz_dataset_csv fuzz_parameter_set fuzz_sidecar fuzz_geometry fuzz_reference_case fuzz_dem_checkpoint fuzz_gas_checkpoint fuzz_hold_record fuzz_spout_run_state fuzz_spout_start)
cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
  -DDEMCAL_SANITIZE=address,undefined -DDEMCAL_BUILD_FUZZERS=ON -DDEMCAL_BUILD_TESTS=OFF -DDEMCAL_BUILD_BENCH=OFF \
  -DDEMCAL_WITH_MPI=OFF ${CMAKE_CXX_COMPILER_LAUNCHER:+-DCMAKE_CXX_COMPILER_LAUNCHER=$CMAKE_CXX_COMPILER_LAUNCHER}
cmake --build build-fuzz -j "${DEMCAL_BUILD_JOBS:-2}" --target "${TARGETS[@]}"
export DEMCAL_FUZZ_REFERENCE_CASE=$PWD/experiments_data/reference_case.toml
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 ASAN_OPTIONS=detect_leaks=1
rc=0
for t in "${TARGETS[@]}"; do
  mkdir -p "build-fuzz/corpus/$t"
  # Inputs up to 4 KiB, or the largest seed (the HDF5 checkpoint seed is 9 KB, the reference case 22 KB).
  max_len=$(find "fuzz/corpus/$t" -type f -printf '%s\n' | sort -n | tail -n 1)
  (( ${max_len:-0} > 4096 )) || max_len=4096
  # The checkpoint target: LeakSanitizer's per-input check reports blocks that
  # libhdf5 allocates on a damaged file (stack inside libhdf5 only; valgrind on
  # the same input in its own process finds nothing definitely lost), so
  # leaks are not checked there (docs/reliability.md "Fuzzing runs"); and
  # libhdf5 allocates (and ASan clears) buffers of the sizes a damaged header
  # declares inside H5Fopen, before demcal can check anything: 13 s for one
  # input under ASan on a loaded machine (0.08 s without): a 60 s timeout; a
  # declared size beyond what malloc can give fails there as it does without
  # ASan (allocator_may_return_null=1: libhdf5 then reports an error).
  extra=(-timeout=10)
  asan=$ASAN_OPTIONS
  [[ $t == fuzz_dem_checkpoint || $t == fuzz_gas_checkpoint ]] && extra=(-detect_leaks=0 -timeout=60) && asan=$ASAN_OPTIONS:allocator_may_return_null=1:detect_leaks=0
  echo "== $t: ${SECONDS_EACH} s, inputs up to $max_len bytes =="
  if ! (cd build-fuzz && ASAN_OPTIONS=$asan "./$t" "${extra[@]}" -max_total_time="$SECONDS_EACH" -max_len="$max_len" -print_final_stats=1 \
          -artifact_prefix="$PWD/crash-$t-" "corpus/$t" "../fuzz/corpus/$t" 2>&1 | tail -n 25); then
    echo "== $t: FINDING (input in build-fuzz/crash-$t-*)"; rc=1
  fi
done
exit $rc
