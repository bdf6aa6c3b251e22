#include "grasp/exact_search.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <vector>

#include "grasp/support_polygon.h"

namespace stablegrasp::grasp::internal {
namespace {

/// The branch and bound of ExactSearch (exact_search.h), with its step and test counts.
class BranchAndBound {
 public:
  BranchAndBound(Evaluator& eval, int64_t max_steps, int64_t max_tests)
      : eval_(eval),
        max_steps_(max_steps),
        max_tests_(max_tests),
        order_(eval.by_angle()),
        sorted_angle_(eval.sorted_angles()) {
    for (int i = 0; i < eval.node_count(); ++i) r_max_ = std::max(r_max_, eval.radius(i));
  }

  int64_t steps() const { return steps_; }  ///< Work so far (PlanResult::bound_steps).

  /// Improves `best` (the GA's result) to the optimum; false when the proof gave up (a cap).
  bool Run(Individual& best) {
    const int n = eval_.fingers();
    std::vector<Eigen::Vector2d> all;
    for (int i = 0; i < eval_.node_count(); ++i) all.push_back(eval_.uv(i));
    // No subset does better than all the nodes' hull, nor than r_max cos(pi / n): an edge whose
    // ends are within r_max of the centre of mass and span an angle a about it passes within
    // r_max cos(a / 2), and some edge of an n-gon around it spans at least 2 pi / n.
    const double top =
        std::min(StaticStabilityMargin(all, eval_.com2()), r_max_ * std::cos(std::numbers::pi / n));
    // A closed set that does this well; the cycles hold the centre of mass inside, so the bound
    // proves nothing about sets with SSM <= 0 (when the best is one, it is not proven).
    const double lo = best.tier == 2 ? std::max(0.0, best.ssm) : 0.0;
    const bool incumbent = best.tier == 2 && best.ssm > 0;
    if (top <= lo) return incumbent;
    // Thresholds from the top down, each step twice the last: the pass that first holds the
    // optimum lists at most about twice the sets above it that the optimum needs.
    double above = top;  // every set above this has been listed and failed
    double step = (top - lo) / 64;
    for (int pass = 0; pass < 1000; ++pass) {
      const double t = std::max(lo, above - step);
      std::vector<Cycle> cycles;
      const bool listed = List(t, above, n, [&](const Cycle& c) {
        cycles.push_back(c);
        return cycles.size() <= kMaxCycles;
      });
      if (GaveUp()) return false;
      if (!listed && step > kTie * top) {  // too many at once (near-equals): a smaller step
        step /= 4;
        continue;
      }
      if (!listed) {
        // A plateau of sets equal to within kTie (a cylinder's rotations): the first of them
        // that passes is optimal to that tolerance; they are tested as they are found.
        Individual found;
        List(t, above, n, [&](const Cycle& c) {
          if (!Accept(c, found)) return !GaveUp();
          best = found;
          return false;
        });
        if (best.tier == 2 && best.ssm > t) return true;
        if (GaveUp()) return false;
        above = t;
        continue;
      }
      std::sort(cycles.begin(), cycles.end(),
                [](const Cycle& a, const Cycle& b) { return a.ssm > b.ssm; });
      for (const Cycle& c : cycles) {
        if (GaveUp()) return false;
        Individual ind;
        if (!Accept(c, ind)) continue;
        best = ind;
        return true;  // every set above t was listed, this is the best of them that passes
      }
      if (GaveUp()) return false;
      if (t <= lo) return incumbent;  // nothing above the incumbent passes: it is optimal
      above = t;
      step *= 2;
    }
    return false;
  }

 private:
  static constexpr size_t kMaxCycles = 4096;  ///< Listed at once (a pass over: a smaller step).
  static constexpr double kTie = 1e-9;        ///< Of the top SSM: sets this close are equal.
  struct Cycle {
    Nodes nodes{};
    int m{0};
    double ssm{0};
  };

  double W(int a, int b) const {
    const Eigen::Vector2d ab = eval_.uv(b) - eval_.uv(a), ac = eval_.com2() - eval_.uv(a);
    const double len = ab.norm();
    return len > 0 ? (ab.x() * ac.y() - ab.y() * ac.x()) / len : -1.0;
  }
  bool PairOk(int a, int b) const {
    const HandLimits& h = eval_.problem().hand;
    const double d2 =
        (eval_.problem().nodes.positions.col(a) - eval_.problem().nodes.positions.col(b))
            .squaredNorm();
    return d2 >= h.min_spacing * h.min_spacing && d2 <= h.max_span * h.max_span;
  }

  /// Gives `sink` every cycle of 3 .. n nodes with SSM in (t, upper], each once (its first node is
  /// its lowest in angle order), until `sink` returns false (then false).
  bool List(double t, double upper, int n, const std::function<bool(const Cycle&)>& sink) {
    const int count = static_cast<int>(order_.size());
    if (r_max_ <= t) return true;
    const double reach_max = std::acos(std::clamp(t / r_max_, -1.0, 1.0));
    std::vector<int> pos;  // positions in order_ of the nodes with r > t
    for (int k = 0; k < count; ++k)
      if (eval_.radius(order_[static_cast<size_t>(k)]) > t) pos.push_back(k);
    Cycle c;
    // Depth-first: c.nodes[0 .. d) chosen at increasing angles from the first.
    std::function<bool(int, double)> extend = [&](int d, double min_w) -> bool {
      if (++steps_ > max_steps_) return false;  // the proof gives up (Run sees steps_)
      const int first = c.nodes[0], last = c.nodes[static_cast<size_t>(d - 1)];
      const double a0 = eval_.angle(first), a_last = eval_.angle(last);
      // Close the cycle here (m = d >= 3): the wrap-around edge.
      if (d >= 3) {
        const double gap = a0 + 2 * std::numbers::pi - a_last;
        if (gap < std::numbers::pi) {
          const double w = W(last, first);
          if (w > t && PairOk(last, first)) {
            Cycle done = c;
            done.m = d;
            done.ssm = std::min(min_w, w);
            if (done.ssm <= upper && !sink(done)) return false;
          }
        }
      }
      if (d == n) return true;
      // The next node: later in angle than `last`, within its reach, and leaving the rest of the
      // way round coverable by the remaining edges (each at most 2 reach_max).
      const double reach_last = std::acos(std::clamp(t / eval_.radius(last), -1.0, 1.0));
      const double earliest = a0 + 2 * std::numbers::pi - (n - d) * 2 * reach_max;
      const double hi_angle = a_last + reach_last + reach_max;
      if (earliest > hi_angle) return true;
      auto it = std::upper_bound(sorted_angle_.begin(), sorted_angle_.end(), a_last);
      if (earliest > a_last) it = std::lower_bound(it, sorted_angle_.end(), earliest);
      for (; it != sorted_angle_.end() && *it <= hi_angle; ++it) {
        if (++steps_ > max_steps_) return false;  // each candidate looked at is a step
        const int v = order_[static_cast<size_t>(it - sorted_angle_.begin())];
        if (eval_.radius(v) <= t) continue;
        const double w = W(last, v);
        if (w <= t || !PairOk(last, v)) continue;
        bool spaced = true;
        for (int k = 0; k + 1 < d && spaced; ++k)
          spaced = PairOk(c.nodes[static_cast<size_t>(k)], v);
        if (!spaced) continue;
        c.nodes[static_cast<size_t>(d)] = v;
        if (!extend(d + 1, std::min(min_w, w))) return false;
      }
      return true;
    };
    for (int k : pos) {
      c.nodes.fill(-1);
      c.nodes[0] = order_[static_cast<size_t>(k)];
      if (!extend(1, std::numeric_limits<double>::infinity())) return false;
    }
    return true;
  }

  /// Hand limits and the closure with its margin for the cycle, filled with interior nodes when
  /// it has fewer than n.
  bool Accept(const Cycle& c, Individual& out) {
    const int n = eval_.fingers();
    Individual ind;
    ind.nodes = c.nodes;
    if (c.m == n) return Check(ind, out);
    // Interior nodes (strictly inside the cycle's polygon: the hull stays the cycle); looking at
    // every node counts as that many steps.
    steps_ += eval_.node_count();
    std::vector<int> inside;
    for (int v = 0; v < eval_.node_count(); ++v) {
      bool in = true;
      for (int k = 0; k < c.m && in; ++k) {
        const int a = c.nodes[static_cast<size_t>(k)],
                  b = c.nodes[static_cast<size_t>((k + 1) % c.m)];
        const Eigen::Vector2d ab = eval_.uv(b) - eval_.uv(a), av = eval_.uv(v) - eval_.uv(a);
        in = ab.x() * av.y() - ab.y() * av.x() > 1e-12 * ab.norm();
      }
      if (in) inside.push_back(v);
    }
    std::function<bool(int, size_t)> fill = [&](int d, size_t from) -> bool {
      if (d == n) return Check(ind, out);
      for (size_t k = from; k < inside.size(); ++k) {
        const int v = inside[k];
        bool ok = true;
        for (int q = 0; q < d && ok; ++q) ok = PairOk(ind.nodes[static_cast<size_t>(q)], v);
        if (!ok) continue;
        ind.nodes[static_cast<size_t>(d)] = v;
        if (fill(d + 1, k + 1)) return true;
        ind.nodes[static_cast<size_t>(d)] = -1;
        if (GaveUp()) return false;
      }
      return false;
    };
    return fill(c.m, 0);
  }

  bool GaveUp() const { return steps_ > max_steps_ || tests_ > max_tests_; }

  bool Check(Individual ind, Individual& out) {
    ++tests_;                                      // every candidate counts towards max_tests_
    if (!eval_.MayClose(ind.nodes)) return false;  // before the hand limits: it is cheaper
    eval_.Evaluate(ind);
    if (!ind.hand_ok) return false;
    eval_.TestClosure(ind);
    if (ind.tier != 2 || !eval_.KeepsMargin(ind)) return false;
    out = ind;
    return true;
  }

  Evaluator& eval_;
  /// Steps (candidates looked at) at most, over all passes: bounds the time of a proof on parts
  /// whose near-optimal sets are too many (then the result is the best found, not proven).
  int64_t max_steps_;
  /// Candidates checked at most: with narrowed cones (run's) thousands above the optimum can fail,
  /// and this bounds the time a proof may take (README, "The main job").
  int64_t max_tests_;
  double r_max_{0};                          ///< The largest radius of a node.
  const std::vector<int>& order_;            ///< The evaluator's nodes by angle ...
  const std::vector<double>& sorted_angle_;  ///< ... and their angles.
  int64_t tests_{0};
  int64_t steps_{0};
};

}  // namespace

ExactResult ExactSearch(Evaluator& eval, const Individual& incumbent, int64_t max_steps,
                        int64_t max_tests) {
  BranchAndBound bound(eval, max_steps, max_tests);
  ExactResult out;
  out.best = incumbent;
  out.proven = bound.Run(out.best);
  out.steps = bound.steps();
  return out;
}

}  // namespace stablegrasp::grasp::internal
