#pragma once
/// @file Small process-wide helpers: wall-clock milliseconds, and the heap policy of the programs.

#include <malloc.h>

#include <chrono>
#include <optional>

#include "core/work_clock.h"

namespace stablegrasp::core {

using Clock = std::chrono::steady_clock;

/// Milliseconds of wall time since `start`.
inline double MillisecondsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

/// Whether an optional deadline is set and has passed: by the work clock (WorkClock: the wall
/// clock outside a work scope), or because the scope's wall-clock cap has.
inline bool Past(const std::optional<Clock::time_point>& deadline) {
  return deadline && (WorkClock::Now() > *deadline || WorkClock::CapPassed());
}

/// Keeps large buffers (a scan's cloud is several MB) in the heap instead of fresh mmap()s, and
/// freed memory with the process: with glibc's defaults every scan's buffers go back to the
/// kernel and the next scan pays first-touch page faults (docs/results.md, "Code comments").
/// Call once at the start of a program (the CLI and the benchmarks do).
inline void KeepLargeBuffersInHeap() {
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
}

}  // namespace stablegrasp::core
