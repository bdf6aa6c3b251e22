#include "core/work_clock.h"

namespace stablegrasp::core {
namespace {

thread_local WorkClock::Scope* current = nullptr;

}  // namespace

WorkClock::Scope::Scope(std::optional<Clock::time_point> wall_cap)
    : outer_(current), wall_cap_(wall_cap) {
  current = this;
}

WorkClock::Scope::~Scope() { current = outer_; }

WorkClock::Clock::time_point WorkClock::Now() {
  if (current == nullptr) return Clock::now();
  return Clock::time_point(std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double, std::micro>(current->spent_us_)));
}

void WorkClock::Charge(double microseconds) {
  if (current != nullptr) current->spent_us_ += microseconds;
}

bool WorkClock::CapPassed() {
  if (current == nullptr || !current->wall_cap_) return false;
  if (!current->cap_hit_ && Clock::now() > *current->wall_cap_) current->cap_hit_ = true;
  return current->cap_hit_;
}

}  // namespace stablegrasp::core
