#pragma once
/// @file Work counted as time, for budgets that end at the same step at any machine load.
/// Inside a WorkClock::Scope the clock advances only by the work charged to it (Charge, in units
/// of a microsecond of a reference machine's registration: docs/results.md, "Deterministic
/// budget"), from a fixed epoch; outside a scope it is the wall clock. A scope may carry a
/// wall-clock cap as a safety net: past it every deadline counts as passed, and the scope says so.
/// The scope is the thread's: work on other threads is not counted in it.

#include <chrono>
#include <optional>

namespace stablegrasp::core {

class WorkClock {
 public:
  using Clock = std::chrono::steady_clock;

  /// The scope's work so far as time after its epoch; the wall clock outside a scope.
  static Clock::time_point Now();
  /// Milliseconds of Now() since `start` (a time point of the same clock).
  static double MillisecondsSince(Clock::time_point start) {
    return std::chrono::duration<double, std::milli>(Now() - start).count();
  }
  /// Charges `microseconds` of work to the thread's scope (nothing outside one).
  static void Charge(double microseconds);
  /// Whether the thread's scope has a wall-clock cap that has passed (then it remembers so).
  static bool CapPassed();

  /// Counts the thread's work from here until it ends; scopes nest (the inner one counts).
  class Scope {
   public:
    explicit Scope(std::optional<Clock::time_point> wall_cap = std::nullopt);
    ~Scope();
    Scope(const Scope&) = delete;
    Scope& operator=(const Scope&) = delete;
    double spent_us() const { return spent_us_; }
    bool cap_hit() const { return cap_hit_; }

   private:
    friend class WorkClock;
    Scope* outer_;
    std::optional<Clock::time_point> wall_cap_;
    double spent_us_{0};
    bool cap_hit_{false};
  };
};

}  // namespace stablegrasp::core
