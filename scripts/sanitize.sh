#!/usr/bin/env bash
# AddressSanitizer + UndefinedBehaviorSanitizer build and tests (README "Sanitizers").
#   scripts/sanitize.sh          the readers of outside input and what makes their inputs:
#                                core_test, geometry_test, datasets_test and simulation_test
#                                (meshes, BOP JSON, PNG, boards, scenes); what .ci/run runs
#   scripts/sanitize.sh full     every test (a cold build is about 16 minutes on 2 cores)
# Build tree: $ASAN_BUILD_DIR or build-asan. Packages: scripts/setup.sh installs them.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${ASAN_BUILD_DIR:-$here/build-asan}
mode=${1:-quick}
generator=()
command -v ninja >/dev/null && generator=(-G Ninja)
if [[ ! -f $build/CMakeCache.txt ]]; then
  cmake -S "$here" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=Release \
    -DSTABLEGRASP_SANITIZE=ON -DSTABLEGRASP_BUILD_BENCHMARKS=OFF >/dev/null
fi
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=0:strict_string_checks=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
export LSAN_OPTIONS=suppressions=$here/tests/sanitizer/lsan.supp:print_suppressions=0
cd "$build"
if [[ $mode == full ]]; then
  echo "sanitize: building every target in $build"
  cmake --build . --parallel "$(nproc)"
  ctest --output-on-failure --parallel "$(nproc)" --timeout 1200
else
  tests=(core_test geometry_test datasets_test simulation_test)
  echo "sanitize: building ${tests[*]} in $build"
  cmake --build . --parallel "$(nproc)" --target "${tests[@]}"
  ctest --output-on-failure --parallel "$(nproc)" --timeout 1200 -L '^unit-sanitized$'
fi
