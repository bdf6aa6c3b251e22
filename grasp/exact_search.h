#pragma once
/// @file Internal to the planner: the exact search (Method::kExact, kAuto), branch and bound from
/// an incumbent to the proven optimum.

#include <cstdint>

#include "grasp/evaluator.h"
#include "grasp/individual.h"

namespace stablegrasp::grasp::internal {

struct ExactResult {
  Individual best;     ///< The optimum when proven, else the best found (at least the incumbent).
  bool proven{false};  ///< The bound closed; false when the proof gave up (a cap).
  int64_t steps{0};    ///< Work (PlanResult::bound_steps).
};

/// Branch and bound for the proven optimum (Method::kExact). The SSM of a set is that of its
/// convex hull (in the plane orthogonal to gravity): the smallest of w(a, b) over its edges a -> b
/// counter-clockwise, w the signed distance of the centre of mass from the line (positive on its
/// left). A set beats a threshold t only if every hull edge has w > t, and w(a, b) <= min(r_a,
/// r_b) (r: a node's distance from the centre of mass), so only nodes with r > t take part and a
/// hull edge spans at most acos(t / r_a) + acos(t / r_b) of angle about the centre of mass. The
/// search enumerates every counter-clockwise cycle of m = 3 .. n such nodes going once around
/// with all edges above t (nodes sorted by angle, windows by binary search), sorts them by SSM
/// and tests them in that order: hand limits, then the closure with its margin; a cycle of m < n
/// nodes takes n - m more nodes inside it (their hull is the cycle), found by backtracking. The
/// first that passes is optimal: every set not listed has SSM <= t. Thresholds go down from the
/// SSM of the hull of all nodes (an upper bound) in doubling steps, each pass listing only the
/// sets between it and the last, to the GA's incumbent (a lower bound); a pass that would list
/// over kMaxCycles takes a smaller step, and a plateau of equal sets is tested as it is listed.
/// `incumbent` is the GA's result; the proof gives up after `max_steps` steps (candidates looked
/// at) or `max_tests` candidates checked.
ExactResult ExactSearch(Evaluator& eval, const Individual& incumbent, int64_t max_steps,
                        int64_t max_tests);

}  // namespace stablegrasp::grasp::internal
