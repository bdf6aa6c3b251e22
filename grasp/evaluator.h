#pragma once
/// @file Internal to the planner: the evaluation of contact sets that every search shares (SSM
/// and hand limits on every call, the closure criterion lazily and cached, the final margin).

#include <cstdint>
#include <unordered_map>
#include <vector>

#include "core/types.h"
#include "grasp/individual.h"
#include "grasp/planner.h"
#include "grasp/problem.h"
#include "grasp/support_polygon.h"

namespace stablegrasp::grasp::internal {

/// Evaluates configurations: SSM on every call, closure lazily and cached.
class Evaluator {
 public:
  Evaluator(const GraspProblem& p, ClosureCriterion criterion, double min_epsilon);

  int fingers() const { return n_; }
  int node_count() const { return static_cast<int>(uv_.size()); }
  const Eigen::Vector2d& uv(int node) const { return uv_[static_cast<size_t>(node)]; }
  const Eigen::Vector2d& com2() const { return com2_; }
  const GraspProblem& problem() const { return p_; }
  double angle(int node) const { return angle_[static_cast<size_t>(node)]; }
  /// Distance of a node from the centre of mass in the plane orthogonal to gravity.
  double radius(int node) const { return radius_[static_cast<size_t>(node)]; }
  /// The nodes sorted by angle about the centre of mass, and their angles in that order.
  const std::vector<int>& by_angle() const { return by_angle_; }
  const std::vector<double>& sorted_angles() const { return sorted_angle_; }
  double torque_scale() const { return torque_scale_; }
  int64_t evaluations() const { return evaluations_; }
  int64_t closure_tests() const { return closure_tests_; }
  int64_t margin_tests() const { return margin_tests_; }

  /// Sorts the nodes angularly, sets key, SSM and hand limits; tier is 0 or (provisionally) 1.
  void Evaluate(Individual& ind);

  /// False when a necessary condition of closure fails (three contacts: ConesMeetTheContactPlane).
  bool MayClose(const Nodes& nodes) const;

  /// Runs (or recalls) the closure test and sets tier 2 when it holds.
  void TestClosure(Individual& ind);

  /// One criterion: the LP closure above only says the origin is inside the wrench hull; the
  /// returned grasp must also have the final check's margin (epsilon >= min_epsilon). Whenever
  /// a closed individual is about to lead (the GA's best, the exhaustive or random search's
  /// best so far), this decides it (ClosedWithMargin, cached); one closed only marginally drops
  /// to tier 1 and its set counts as not closed from then on. The search so never returns a
  /// marginal grasp while a better-margined one it has seen exists. Eq. 2 searches are left as
  /// they are (the paper's criterion, verified by the hull afterwards).
  bool KeepsMargin(Individual& ind);

  core::Points3 Gather(const Nodes& nodes, const core::Points3& from) const;

  /// Each contact's friction coefficient (the problem's per-node one, or mu).
  std::vector<double> Friction(const Nodes& nodes) const;

 private:
  bool HandOk(const Nodes& nodes) const;

  bool PlaneTestApplies() const { return criterion_ == ClosureCriterion::kWrench && n_ == 3; }
  /// MayClose with the contacts already gathered.
  bool MayClose(const Nodes& nodes, const core::Points3& pos, const core::Points3& nrm) const;

  bool Closure(const Nodes& nodes) const;

  const GraspProblem& p_;
  int n_;
  ClosureCriterion criterion_;
  double min_epsilon_;
  double torque_scale_;
  PlaneProjection plane_;
  Eigen::Vector2d com2_;
  std::vector<Eigen::Vector2d> uv_;
  std::vector<double> angle_, radius_;
  std::vector<int> by_angle_;
  std::vector<double> sorted_angle_;
  std::unordered_map<Nodes, bool, KeyHash> cache_;
  std::unordered_map<Nodes, bool, KeyHash> margin_;
  int64_t evaluations_{0};
  int64_t closure_tests_{0};
  int64_t margin_tests_{0};
};

}  // namespace stablegrasp::grasp::internal
