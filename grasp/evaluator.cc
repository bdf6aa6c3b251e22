#include "grasp/evaluator.h"

#include <algorithm>
#include <cmath>
#include <span>

#include "grasp/accessibility.h"
#include "grasp/force_closure.h"
#include "grasp/friction_cone.h"

namespace stablegrasp::grasp::internal {

Evaluator::Evaluator(const GraspProblem& p, ClosureCriterion criterion, double min_epsilon)
    : p_(p),
      n_(p.fingers),
      criterion_(criterion),
      min_epsilon_(min_epsilon),
      torque_scale_(ResolveTorqueScale(p)) {
  plane_ = PlaneProjection::OrthogonalTo(p.gravity);
  com2_ = plane_.Project(p.center_of_mass);
  const int count = p.nodes.size();
  uv_.resize(static_cast<size_t>(count));
  angle_.resize(static_cast<size_t>(count));
  radius_.resize(static_cast<size_t>(count));
  for (int i = 0; i < count; ++i) {
    uv_[static_cast<size_t>(i)] = plane_.Project(p.nodes.positions.col(i));
    const Eigen::Vector2d d = uv_[static_cast<size_t>(i)] - com2_;
    angle_[static_cast<size_t>(i)] = std::atan2(d.y(), d.x());
    radius_[static_cast<size_t>(i)] = d.norm();
  }
  by_angle_.resize(static_cast<size_t>(count));
  for (int i = 0; i < count; ++i) by_angle_[static_cast<size_t>(i)] = i;
  std::sort(by_angle_.begin(), by_angle_.end(),
            [this](int a, int b) { return angle(a) < angle(b); });
  for (int i : by_angle_) sorted_angle_.push_back(angle(i));
}

void Evaluator::Evaluate(Individual& ind) {
  ++evaluations_;
  SortSmall(ind.nodes, n_, [this](int a, int b) { return angle(a) < angle(b); });
  ind.key = SortedKey(ind.nodes, n_);
  std::array<Eigen::Vector2d, kMaxFingers> pts;
  for (int i = 0; i < n_; ++i) pts[static_cast<size_t>(i)] = uv_[static_cast<size_t>(ind.nodes[i])];
  ind.ssm = StaticStabilityMargin(
      std::span<const Eigen::Vector2d>(pts.data(), static_cast<size_t>(n_)), com2_);
  ind.hand_ok = HandOk(ind.nodes);
  ind.closure = false;
  ind.tier = ind.hand_ok ? 1 : 0;
}

bool Evaluator::MayClose(const Nodes& nodes) const {
  if (!PlaneTestApplies()) return true;
  return MayClose(nodes, Gather(nodes, p_.nodes.positions), Gather(nodes, p_.nodes.normals));
}

void Evaluator::TestClosure(Individual& ind) {
  auto it = cache_.find(ind.key);
  if (it == cache_.end()) {
    ++closure_tests_;
    it = cache_.emplace(ind.key, Closure(ind.nodes)).first;
  }
  ind.closure = it->second;
  if (ind.hand_ok && ind.closure) ind.tier = 2;
}

bool Evaluator::KeepsMargin(Individual& ind) {
  if (ind.tier != 2) return false;
  if (criterion_ != ClosureCriterion::kWrench) return true;
  auto it = margin_.find(ind.key);
  if (it == margin_.end()) {
    ++margin_tests_;
    const core::Points3 pos = Gather(ind.nodes, p_.nodes.positions);
    const core::Points3 nrm = Gather(ind.nodes, p_.nodes.normals);
    const bool kept =
        ClosedWithMargin(PrimitiveWrenches(pos, nrm, p_.center_of_mass, Friction(ind.nodes),
                                           p_.cone_edges, torque_scale_),
                         min_epsilon_);
    it = margin_.emplace(ind.key, kept).first;
  }
  if (!it->second) {
    ind.closure = false;
    ind.tier = 1;
    cache_[ind.key] = false;
  }
  return it->second;
}

core::Points3 Evaluator::Gather(const Nodes& nodes, const core::Points3& from) const {
  core::Points3 out(3, n_);
  for (int i = 0; i < n_; ++i) out.col(i) = from.col(nodes[static_cast<size_t>(i)]);
  return out;
}

std::vector<double> Evaluator::Friction(const Nodes& nodes) const {
  std::vector<double> out(static_cast<size_t>(n_), p_.mu);
  if (!p_.node_mu.empty())
    for (int i = 0; i < n_; ++i)
      out[static_cast<size_t>(i)] = p_.node_mu[static_cast<size_t>(nodes[static_cast<size_t>(i)])];
  return out;
}

bool Evaluator::HandOk(const Nodes& nodes) const {
  const double lo2 = p_.hand.min_spacing * p_.hand.min_spacing;
  const double hi2 = p_.hand.max_span * p_.hand.max_span;
  for (int i = 0; i < n_; ++i)
    for (int j = i + 1; j < n_; ++j) {
      const double d2 = (p_.nodes.positions.col(nodes[static_cast<size_t>(i)]) -
                         p_.nodes.positions.col(nodes[static_cast<size_t>(j)]))
                            .squaredNorm();
      if (d2 < lo2 || d2 > hi2) return false;
    }
  if (p_.hand.fingertip_radius > 0) {
    FingertipParams tip;
    tip.radius = p_.hand.fingertip_radius;
    tip.approach_distance = p_.hand.approach_distance;
    for (int i = 0; i < n_; ++i)
      for (int j = i + 1; j < n_; ++j) {
        const int a = nodes[static_cast<size_t>(i)], b = nodes[static_cast<size_t>(j)];
        const core::Points3& d =
            p_.approach.cols() == p_.nodes.normals.cols() ? p_.approach : p_.nodes.normals;
        if (!ApproachPathsClear(p_.nodes.positions.col(a), p_.nodes.normals.col(a), d.col(a),
                                p_.nodes.positions.col(b), p_.nodes.normals.col(b), d.col(b), tip))
          return false;
      }
  }
  return true;
}

bool Evaluator::MayClose(const Nodes& nodes, const core::Points3& pos,
                         const core::Points3& nrm) const {
  return !PlaneTestApplies() || ConesMeetTheContactPlane(pos, nrm, Friction(nodes).data());
}

bool Evaluator::Closure(const Nodes& nodes) const {
  const core::Points3 pos = Gather(nodes, p_.nodes.positions);
  const core::Points3 nrm = Gather(nodes, p_.nodes.normals);
  if (!MayClose(nodes, pos, nrm)) return false;  // most triangles, before the LP
  if (p_.node_mu.empty()) {
    if (criterion_ == ClosureCriterion::kProjectedCones)
      return ProjectedComInsideCones(pos, nrm, p_.center_of_mass, p_.gravity, p_.mu, p_.cone_edges);
    return TestForceClosure(
               PrimitiveWrenches(pos, nrm, p_.center_of_mass, p_.mu, p_.cone_edges, torque_scale_))
        .force_closure;
  }
  const std::vector<double> mu = Friction(nodes);
  if (criterion_ == ClosureCriterion::kProjectedCones)  // the smallest cone for all (Eq. 2)
    return ProjectedComInsideCones(pos, nrm, p_.center_of_mass, p_.gravity,
                                   *std::min_element(mu.begin(), mu.end()), p_.cone_edges);
  return TestForceClosure(
             PrimitiveWrenches(pos, nrm, p_.center_of_mass, mu, p_.cone_edges, torque_scale_))
      .force_closure;
}

}  // namespace stablegrasp::grasp::internal
