#!/usr/bin/env bash
# libFuzzer targets for the readers of outside input (README "Fuzzing", tests/fuzz/):
#   scripts/fuzz.sh                  build them (clang, ASan + UBSan) in build-fuzz and run each
#                                    on a fixed number of inputs (ctest -L fuzz); what .ci/run runs
#   scripts/fuzz.sh long SECONDS     each target for SECONDS, printing executions and coverage,
#                                    from a new random seed each time (to discover)
#   scripts/fuzz.sh run TARGET SECONDS BINARY   one target (what the ctest runs)
# libFuzzer's seed: $FUZZ_SEED, default 1 for the quick (ctest, CI) runs, which also stop after a
# fixed number of inputs (about 15 s each here; SECONDS is then only a cap), so that a commit's CI
# tries the same mutations on any machine (a time limit alone made CI, slower or faster, meet an
# input the same seed never reached here); 0 (a new one each run, time-limited) for `long`.
# A crash, leak or timeout fails with the input saved under build-fuzz/artifacts/; make it a
# regression test, then fix it. Build tree: $FUZZ_BUILD_DIR or build-fuzz.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${FUZZ_BUILD_DIR:-$here/build-fuzz}
mode=${1:-quick}
targets=(fuzz_mesh fuzz_bop_json fuzz_png fuzz_scene fuzz_results)

if [[ $mode == run ]]; then
  target=$2 seconds=$3 bin=$4
  # Leaks inside Debian's libraries our code cannot free (Assimp's error paths) are suppressed.
  export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1}
  export LSAN_OPTIONS=suppressions=$here/tests/sanitizer/lsan.supp:print_suppressions=0
  work=$(mktemp -d)
  trap 'rm -rf "$work"' EXIT
  cp -r "$here/tests/fuzz/corpus/$target" "$work/corpus"
  mkdir -p "$build/artifacts"
  # What the fuzzers found before (tests/fuzz/regressions/TARGET-*) first: each must pass.
  for input in "$here"/tests/fuzz/regressions/"$target"-*; do
    [[ -f $input ]] || continue
    "$bin" -timeout=10 -rss_limit_mb=2048 "$input" >/dev/null 2>&1 ||
      { echo "fuzz: $target fails on $input again" >&2; exit 1; }
  done
  # -timeout: one input may take 10 s at most (a hang fails); -rss_limit_mb: 2 GiB.
  # The whole output (with any stack) is kept in build-fuzz/artifacts/TARGET.log; a summary here.
  declare -A runs=([fuzz_mesh]=8000 [fuzz_bop_json]=25000 [fuzz_png]=75000 [fuzz_scene]=16000
                   [fuzz_results]=40000)
  limit=()
  [[ ${FUZZ_SEED:-1} != 0 ]] && limit=(-runs="${FUZZ_RUNS:-${runs[$target]}}")
  "$bin" -seed="${FUZZ_SEED:-1}" "${limit[@]}" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
    -artifact_prefix="$build/artifacts/$target-" "$work/corpus" 2>&1 |
    tee "$build/artifacts/$target.log" |
    grep -E "^(#[0-9]+ *DONE|stat::number_of_executed_units|stat::new_units_added|INFO: -max_len|==[0-9]+== ?ERROR|SUMMARY|artifact_prefix|Test unit written|ai_assert|terminate called|  what\(\))|cov:" |
    tail -8
  exit "${PIPESTATUS[0]}"
fi

command -v clang++ >/dev/null || { echo "fuzz: clang++ not found (apt-get install clang libclang-rt-14-dev)" >&2; exit 3; }
generator=()
command -v ninja >/dev/null && generator=(-G Ninja)
if [[ ! -f $build/CMakeCache.txt ]]; then
  CC=clang CXX=clang++ cmake -S "$here" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=Release \
    -DSTABLEGRASP_FUZZ=ON -DSTABLEGRASP_BUILD_TESTS=OFF -DSTABLEGRASP_BUILD_BENCHMARKS=OFF >/dev/null
fi
echo "fuzz: building ${targets[*]} in $build"
cmake --build "$build" --parallel "$(nproc)" --target "${targets[@]}"
cd "$build"
if [[ $mode == long ]]; then
  seconds=${2:?usage: fuzz.sh long SECONDS}
  export FUZZ_SEED=${FUZZ_SEED:-0}
  for t in "${targets[@]}"; do
    echo "== $t, $seconds s"
    bash "$here/scripts/fuzz.sh" run "$t" "$seconds" "$build/tests/fuzz/$t"
  done
else
  ctest --output-on-failure -L fuzz
fi
