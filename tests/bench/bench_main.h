#pragma once
// The benchmarks' main: the heap policy of the stablegrasp CLI, then Google Benchmark's own.

#include <benchmark/benchmark.h>

#include "core/process.h"

#define STABLEGRASP_BENCHMARK_MAIN()                         \
  int main(int argc, char** argv) {                          \
    stablegrasp::core::KeepLargeBuffersInHeap();             \
    benchmark::Initialize(&argc, argv);                      \
    if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1; \
    benchmark::RunSpecifiedBenchmarks();                     \
    benchmark::Shutdown();                                   \
    return 0;                                                \
  }                                                          \
  static_assert(true)
