#pragma once
/// @file Small process-wide helpers: wall-clock milliseconds, and the heap policy of the programs.

#include <malloc.h>

#include <chrono>
#include <optional>

namespace stablegrasp::core {

using Clock = std::chrono::steady_clock;

/// Milliseconds of wall time since `start`.
inline double MillisecondsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

/// Whether an optional deadline is set and has passed.
inline bool Past(const std::optional<Clock::time_point>& deadline) {
  return deadline && Clock::now() > *deadline;
}

/// Keeps large buffers (a scan's cloud is 7 MB) in the heap instead of fresh mmap()s, and freed
/// memory with the process: with glibc's defaults every scan's buffers were returned to the
/// kernel, and first-touch page faults made depth-to-cloud 20 ms instead of 1.6 ms on this VM.
/// Call once at the start of a program (the CLI and the benchmarks do).
inline void KeepLargeBuffersInHeap() {
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
}

}  // namespace stablegrasp::core
