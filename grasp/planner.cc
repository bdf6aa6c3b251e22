#include "grasp/planner.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <functional>
#include <memory>
#include <limits>
#include <numbers>
#include <sstream>
#include <unordered_map>
#include <unordered_set>

#include "core/error.h"
#include "core/point_grid.h"
#include "core/random.h"
#include "grasp/accessibility.h"
#include "grasp/force_closure.h"
#include "grasp/friction_cone.h"
#include "grasp/support_polygon.h"

namespace stablegrasp::grasp {
namespace {

constexpr int kMaxFingers = 5;
using Nodes = std::array<int, kMaxFingers>;

using core::Rng;

/// Fitness, compared lexicographically: tier 2 = hand limits and closure hold, 1 = hand limits
/// hold, 0 = neither; then SSM.
struct Individual {
  Nodes nodes{};  ///< Angular order around the projected centre of mass; unused slots are -1.
  Nodes key{};    ///< Sorted node indices: the identity of the set.
  int tier{0};
  double ssm{-std::numeric_limits<double>::infinity()};
  bool hand_ok{false};
  bool closure{false};
};

/// Insertion sort of the first n (<= 5) entries: faster than std::sort at this size.
template <typename Less>
void SortSmall(Nodes& a, int n, Less less) {
  for (int i = 1; i < n; ++i) {
    const int v = a[static_cast<size_t>(i)];
    int j = i - 1;
    for (; j >= 0 && less(v, a[static_cast<size_t>(j)]); --j)
      a[static_cast<size_t>(j + 1)] = a[static_cast<size_t>(j)];
    a[static_cast<size_t>(j + 1)] = v;
  }
}
Nodes SortedKey(const Nodes& nodes, int n) {
  Nodes k = nodes;
  SortSmall(k, n, [](int x, int y) { return x < y; });
  return k;
}

bool Better(int tier_a, double ssm_a, const Individual& b) {
  return tier_a != b.tier ? tier_a > b.tier : ssm_a > b.ssm;
}
bool Better(const Individual& a, const Individual& b) { return Better(a.tier, a.ssm, b); }

struct KeyHash {
  size_t operator()(const Nodes& k) const {
    uint64_t h = 1469598103934665603ull;
    for (int v : k) h = (h ^ static_cast<uint64_t>(static_cast<uint32_t>(v))) * 1099511628211ull;
    return static_cast<size_t>(h);
  }
};

/// Evaluates configurations: SSM on every call, closure lazily and cached.
class Evaluator {
 public:
  Evaluator(const GraspProblem& p, ClosureCriterion criterion, double min_epsilon)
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
  void Evaluate(Individual& ind) {
    ++evaluations_;
    SortSmall(ind.nodes, n_, [this](int a, int b) { return angle(a) < angle(b); });
    ind.key = SortedKey(ind.nodes, n_);
    std::array<Eigen::Vector2d, kMaxFingers> pts;
    for (int i = 0; i < n_; ++i)
      pts[static_cast<size_t>(i)] = uv_[static_cast<size_t>(ind.nodes[i])];
    ind.ssm = StaticStabilityMargin(
        std::span<const Eigen::Vector2d>(pts.data(), static_cast<size_t>(n_)), com2_);
    ind.hand_ok = HandOk(ind.nodes);
    ind.closure = false;
    ind.tier = ind.hand_ok ? 1 : 0;
  }

  /// False when a necessary condition of closure fails (three contacts: ConesMeetTheContactPlane).
  bool MayClose(const Nodes& nodes) const {
    if (!PlaneTestApplies()) return true;
    return MayClose(nodes, Gather(nodes, p_.nodes.positions), Gather(nodes, p_.nodes.normals));
  }

  /// Runs (or recalls) the closure test and sets tier 2 when it holds.
  void TestClosure(Individual& ind) {
    auto it = cache_.find(ind.key);
    if (it == cache_.end()) {
      ++closure_tests_;
      it = cache_.emplace(ind.key, Closure(ind.nodes)).first;
    }
    ind.closure = it->second;
    if (ind.hand_ok && ind.closure) ind.tier = 2;
  }

  /// One criterion: the LP closure above only says the origin is inside the wrench hull; the
  /// returned grasp must also have the final check's margin (epsilon >= min_epsilon). Whenever
  /// a closed individual is about to lead (the GA's best, the exhaustive or random search's
  /// best so far), this decides it (ClosedWithMargin, cached); one closed only marginally drops
  /// to tier 1 and its set counts as not closed from then on. The search so never returns a
  /// marginal grasp while a better-margined one it has seen exists. Eq. 2 searches are left as
  /// they are (the paper's criterion, verified by the hull afterwards).
  bool KeepsMargin(Individual& ind) {
    if (ind.tier != 2) return false;
    if (criterion_ != ClosureCriterion::kWrench) return true;
    auto it = margin_.find(ind.key);
    if (it == margin_.end()) {
      ++margin_tests_;
      const core::Points3 pos = Gather(ind.nodes, p_.nodes.positions);
      const core::Points3 nrm = Gather(ind.nodes, p_.nodes.normals);
      const bool kept = ClosedWithMargin(
          PrimitiveWrenches(pos, nrm, p_.center_of_mass, Friction(ind.nodes), p_.cone_edges,
                            torque_scale_),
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

  core::Points3 Gather(const Nodes& nodes, const core::Points3& from) const {
    core::Points3 out(3, n_);
    for (int i = 0; i < n_; ++i) out.col(i) = from.col(nodes[static_cast<size_t>(i)]);
    return out;
  }

  /// Each contact's friction coefficient (the problem's per-node one, or mu).
  std::vector<double> Friction(const Nodes& nodes) const {
    std::vector<double> out(static_cast<size_t>(n_), p_.mu);
    if (!p_.node_mu.empty())
      for (int i = 0; i < n_; ++i)
        out[static_cast<size_t>(i)] = p_.node_mu[static_cast<size_t>(nodes[static_cast<size_t>(i)])];
    return out;
  }

 private:
  bool HandOk(const Nodes& nodes) const {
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
                                  p_.nodes.positions.col(b), p_.nodes.normals.col(b), d.col(b),
                                  tip))
            return false;
        }
    }
    return true;
  }

  bool PlaneTestApplies() const { return criterion_ == ClosureCriterion::kWrench && n_ == 3; }
  /// MayClose with the contacts already gathered.
  bool MayClose(const Nodes& nodes, const core::Points3& pos, const core::Points3& nrm) const {
    return !PlaneTestApplies() || ConesMeetTheContactPlane(pos, nrm, Friction(nodes).data());
  }

  bool Closure(const Nodes& nodes) const {
    const core::Points3 pos = Gather(nodes, p_.nodes.positions);
    const core::Points3 nrm = Gather(nodes, p_.nodes.normals);
    if (!MayClose(nodes, pos, nrm)) return false;  // most triangles, before the LP
    if (p_.node_mu.empty()) {
      if (criterion_ == ClosureCriterion::kProjectedCones)
        return ProjectedComInsideCones(pos, nrm, p_.center_of_mass, p_.gravity, p_.mu,
                                       p_.cone_edges);
      return TestForceClosure(PrimitiveWrenches(pos, nrm, p_.center_of_mass, p_.mu,
                                                p_.cone_edges, torque_scale_))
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

/// Draws `n` distinct nodes uniformly.
Individual RandomIndividual(Rng& rng, int n, int count) {
  Individual ind;
  ind.nodes.fill(-1);
  for (int i = 0; i < n; ++i) {
    int v;
    do v = rng.Index(count);
    while (std::find(ind.nodes.begin(), ind.nodes.begin() + i, v) != ind.nodes.begin() + i);
    ind.nodes[static_cast<size_t>(i)] = v;
  }
  return ind;
}

/// Up to `k` nearest nodes of a node (for local mutations), from a uniform grid, each node's
/// found on first use: a GA touches a fraction of 5,000 nodes, and all of them cost ms.
class NearbyNodes {
 public:
  NearbyNodes(const core::Points3& pts, int k)
      : pts_(pts), k_(k), lo_(pts.rowwise().minCoeff()), lists_(static_cast<size_t>(pts.cols())),
        done_(static_cast<size_t>(pts.cols()), 0) {
    const int count = static_cast<int>(pts.cols());
    const Eigen::Vector3d hi = pts.rowwise().maxCoeff();
    const double extent = std::max((hi - lo_).maxCoeff(), 1e-12);
    // Surface nodes: about count * (h / extent)^2 per cell; aim for ~k in the 3x3x3 block.
    const double h =
        std::max(extent * std::sqrt(static_cast<double>(k) / (3.0 * count)), extent * 1e-6);
    grid_ = std::make_unique<core::PointGrid>(h, lo_);
    for (int i = 0; i < count; ++i) grid_->Insert(i, pts.col(i));
  }
  const std::vector<int>& Of(int i) {
    std::vector<int>& out = lists_[static_cast<size_t>(i)];
    if (done_[static_cast<size_t>(i)]) return out;
    done_[static_cast<size_t>(i)] = 1;
    cand_.clear();
    grid_->ForEachNear(pts_.col(i), [&](int j) {
      if (j != i) cand_.emplace_back((pts_.col(j) - pts_.col(i)).squaredNorm(), j);
      return true;
    });
    const size_t keep = std::min(cand_.size(), static_cast<size_t>(k_));
    std::partial_sort(cand_.begin(), cand_.begin() + static_cast<long>(keep), cand_.end());
    for (size_t j = 0; j < keep; ++j) out.push_back(cand_[j].second);
    return out;
  }

 private:
  const core::Points3& pts_;
  int k_;
  Eigen::Vector3d lo_;
  std::unique_ptr<core::PointGrid> grid_;
  std::vector<std::vector<int>> lists_;
  std::vector<uint8_t> done_;
  std::vector<std::pair<double, int>> cand_;
};

bool HasDuplicate(const Nodes& nodes, int n, int at) {
  for (int i = 0; i < n; ++i)
    if (i != at && nodes[static_cast<size_t>(i)] == nodes[static_cast<size_t>(at)]) return true;
  return false;
}

class GeneticSearch {
 public:
  GeneticSearch(Evaluator& eval, const PlannerParams& params, Rng& rng,
                const core::Points3& positions)
      : eval_(eval), params_(params), rng_(rng), n_(eval.fingers()) {
    if (params.local_mutation > 0 && params.neighbours > 0)
      nearby_ = std::make_unique<NearbyNodes>(positions, params.neighbours);
  }

  void Run(PlanResult& result, Individual& best_out, Individual& initial_out) {
    const int pop_size = std::max(params_.population, 2);
    const int count = eval_.node_count();
    std::vector<Individual> pop;
    for (int i = 0; i < pop_size && !BudgetSpent(); ++i) {
      Individual ind = RandomIndividual(rng_, n_, count);
      eval_.Evaluate(ind);
      if (i == 0) initial_out = ind;
      Admit(ind, pop);
    }
    if (initial_out.hand_ok) eval_.TestClosure(initial_out);
    if (params_.seed_polygons > 0) SeedPolygons(pop);
    std::sort(pop.begin(), pop.end(), [](const auto& a, const auto& b) { return Better(a, b); });
    SettleFront(pop);

    int stall = 0;
    int generation = 0;
    std::vector<Individual> children;
    while (generation < params_.max_generations && stall < params_.stall_generations &&
           !BudgetSpent()) {
      ++generation;
      const Individual before = pop.front();
      const Individual& worst = pop.back();
      const bool full = static_cast<int>(pop.size()) >= pop_size;
      children.clear();
      for (int c = 0; c < params_.offspring && !BudgetSpent(); ++c) {
        const Individual& a = pop[Tournament(pop.size())];
        const Individual& b = pop[Tournament(pop.size())];
        Individual child = rng_.Uniform() < params_.crossover_rate ? Crossover(a, b) : a;
        if (rng_.Uniform() < params_.mutation_rate || SameSet(child, a) || SameSet(child, b))
          Mutate(child);
        Repair(child, count);
        if (members_.count(SortedKey(child.nodes, n_)) != 0)
          continue;  // already alive: no new information
        eval_.Evaluate(child);
        if (child.hand_ok) {
          // Lazy closure: a child that cannot beat the worst member even if closed is dropped
          // without the (expensive) test; the search is exactly the same.
          if (full && !Better(2, child.ssm, worst)) continue;
          eval_.TestClosure(child);
        }
        if (full && !Better(child, worst)) continue;
        members_.insert(child.key);
        children.push_back(child);
      }
      pop.insert(pop.end(), children.begin(), children.end());
      std::stable_sort(pop.begin(), pop.end(),
                       [](const auto& x, const auto& y) { return Better(x, y); });
      SettleFront(pop);
      while (static_cast<int>(pop.size()) > pop_size) {
        members_.erase(pop.back().key);
        pop.pop_back();
      }
      const Individual& best = pop.front();
      const bool improved =
          best.tier > before.tier ||
          (best.tier == before.tier && best.ssm > before.ssm + params_.stall_tolerance);
      stall = improved ? 0 : stall + 1;
      result.best_ssm_history.push_back(best.tier == 2 ? best.ssm
                                                       : std::numeric_limits<double>::quiet_NaN());
    }
    result.generations = generation;
    best_out = pop.front();
  }

 private:
  /// An evaluated configuration joins the first population unless it is there already (its
  /// closure tested when it keeps the hand limits).
  void Admit(Individual& ind, std::vector<Individual>& pop) {
    if (members_.count(ind.key) != 0) return;
    if (ind.hand_ok) eval_.TestClosure(ind);
    members_.insert(ind.key);
    pop.push_back(ind);
  }
  /// Seeds from a geometric construction: the SSM optimum is near a regular polygon of far nodes
  /// around the centre of mass, so for each of seed_polygons turns of a regular n-gon the node
  /// farthest from the centre of mass within an eighth of a sector of each corner's direction
  /// joins the population (on teeth and lumps the random start alone can miss the best basin).
  void SeedPolygons(std::vector<Individual>& pop) {
    const std::vector<int>& order = eval_.by_angle();
    const std::vector<double>& angles = eval_.sorted_angles();
    const double sector = 2 * std::numbers::pi / n_;
    auto farthest_near = [&](double a) {  // within sector / 8 of angle a (wrapped)
      int best = -1;
      double best_r = -1;
      for (const double shift : {-2 * std::numbers::pi, 0.0, 2 * std::numbers::pi}) {
        const double lo = a + shift - sector / 8, hi = a + shift + sector / 8;
        for (auto it = std::lower_bound(angles.begin(), angles.end(), lo);
             it != angles.end() && *it <= hi; ++it) {
          const int v = order[static_cast<size_t>(it - angles.begin())];
          if (eval_.radius(v) > best_r) best_r = eval_.radius(v), best = v;
        }
      }
      return best;
    };
    for (int k = 0; k < params_.seed_polygons && !BudgetSpent(); ++k) {
      Individual ind;
      ind.nodes.fill(-1);
      bool ok = true;
      for (int j = 0; j < n_ && ok; ++j) {
        const double a = -std::numbers::pi + sector * (j + static_cast<double>(k) / params_.seed_polygons);
        const int v = farthest_near(a);
        ok = v >= 0 && std::find(ind.nodes.begin(), ind.nodes.begin() + j, v) == ind.nodes.begin() + j;
        ind.nodes[static_cast<size_t>(j)] = v;
      }
      if (!ok) continue;
      eval_.Evaluate(ind);
      Admit(ind, pop);
    }
  }
  /// The sorted population's leader must keep the final margin; one that does not drops to its
  /// place among the tier-1 members, until a leader does (or none is closed).
  void SettleFront(std::vector<Individual>& pop) {
    while (!pop.empty() && pop.front().tier == 2 && !eval_.KeepsMargin(pop.front()))
      std::stable_sort(pop.begin(), pop.end(),
                       [](const auto& x, const auto& y) { return Better(x, y); });
  }
  bool BudgetSpent() const {
    return params_.max_evaluations > 0 && eval_.evaluations() >= params_.max_evaluations;
  }
  size_t Tournament(size_t size) {
    const size_t i = static_cast<size_t>(rng_.Index(static_cast<int>(size)));
    const size_t j = static_cast<size_t>(rng_.Index(static_cast<int>(size)));
    return std::min(i, j);  // the population is sorted best first
  }
  bool SameSet(const Individual& x, const Individual& y) const {
    return SortedKey(x.nodes, n_) == y.key;
  }
  /// One-point crossover in angular order, after rotating b's fingers to line up with a's.
  Individual Crossover(const Individual& a, const Individual& b) {
    int shift = 0;
    double best = std::numeric_limits<double>::infinity();
    for (int s = 0; s < n_; ++s) {
      double cost = 0;
      for (int i = 0; i < n_; ++i) {
        const double d = std::remainder(eval_.angle(a.nodes[static_cast<size_t>(i)]) -
                                            eval_.angle(b.nodes[static_cast<size_t>((i + s) % n_)]),
                                        2 * std::numbers::pi);
        cost += std::abs(d);
      }
      if (cost < best) best = cost, shift = s;
    }
    Individual child = a;
    const int cut = 1 + rng_.Index(n_ - 1);
    for (int i = cut; i < n_; ++i)
      child.nodes[static_cast<size_t>(i)] = b.nodes[static_cast<size_t>((i + shift) % n_)];
    return child;
  }
  void Mutate(Individual& child) {
    const int f = rng_.Index(n_);
    int& node = child.nodes[static_cast<size_t>(f)];
    const std::vector<int>* near_list =
        nearby_ && rng_.Uniform() < params_.local_mutation ? &nearby_->Of(node) : nullptr;
    if (near_list && !near_list->empty()) {
      const auto& near = *near_list;
      node = near[static_cast<size_t>(rng_.Index(static_cast<int>(near.size())))];
    } else {
      node = rng_.Index(eval_.node_count());
    }
  }
  void Repair(Individual& child, int count) {
    for (int i = 0; i < n_; ++i)
      while (HasDuplicate(child.nodes, n_, i))
        child.nodes[static_cast<size_t>(i)] = rng_.Index(count);
  }

  Evaluator& eval_;
  const PlannerParams& params_;
  Rng& rng_;
  int n_;
  std::unique_ptr<NearbyNodes> nearby_;
  std::unordered_set<Nodes, KeyHash> members_;
};

void RandomSearch(Evaluator& eval, const PlannerParams& params, Rng& rng, Individual& best,
                  Individual& initial) {
  for (int64_t e = 0; e < params.max_evaluations; ++e) {
    Individual ind = RandomIndividual(rng, eval.fingers(), eval.node_count());
    eval.Evaluate(ind);
    if (ind.hand_ok && (e == 0 || Better(2, ind.ssm, best))) eval.TestClosure(ind);
    if (ind.tier == 2 && (e == 0 || Better(ind, best))) eval.KeepsMargin(ind);
    if (e == 0) initial = ind;
    if (e == 0 || Better(ind, best)) best = ind;
  }
}

int64_t Binomial(int n, int k) {
  long double r = 1;
  for (int i = 1; i <= k; ++i) r = r * (n - k + i) / i;
  return r > 9e18L ? std::numeric_limits<int64_t>::max() : static_cast<int64_t>(std::llround(r));
}

bool ExhaustiveSearch(Evaluator& eval, const PlannerParams& params, Individual& best,
                      Individual& initial) {
  const int n = eval.fingers(), count = eval.node_count();
  const int64_t total = Binomial(count, n);
  if (total > params.exhaustive_limit) {
    std::ostringstream msg;
    msg << "exhaustive search over " << count << " nodes with " << n << " fingers means " << total
        << " configurations (limit " << params.exhaustive_limit
        << "): use --method ga, or fewer nodes (--spacing)";
    throw core::InputError(msg.str());
  }
  std::array<int, kMaxFingers> c{};
  for (int i = 0; i < n; ++i) c[static_cast<size_t>(i)] = i;
  bool first = true;
  while (true) {
    if (params.max_evaluations > 0 && eval.evaluations() >= params.max_evaluations) return false;
    Individual ind;
    ind.nodes.fill(-1);
    std::copy(c.begin(), c.begin() + n, ind.nodes.begin());
    eval.Evaluate(ind);
    if (ind.hand_ok && (first || Better(2, ind.ssm, best))) eval.TestClosure(ind);
    if (ind.tier == 2 && (first || Better(ind, best))) eval.KeepsMargin(ind);
    if (first) initial = ind;
    if (first || Better(ind, best)) best = ind;
    first = false;
    int i = n - 1;
    while (i >= 0 && c[static_cast<size_t>(i)] == count - n + i) --i;
    if (i < 0) return true;
    ++c[static_cast<size_t>(i)];
    for (int j = i + 1; j < n; ++j) c[static_cast<size_t>(j)] = c[static_cast<size_t>(j - 1)] + 1;
  }
}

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
class ExactSearch {
 public:
  ExactSearch(Evaluator& eval, int64_t max_steps, int64_t max_tests)
      : eval_(eval), max_steps_(max_steps), max_tests_(max_tests), order_(eval.by_angle()),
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
    const double top = std::min(StaticStabilityMargin(all, eval_.com2()),
                                r_max_ * std::cos(std::numbers::pi / n));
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
  static constexpr double kTie = 1e-9;         ///< Of the top SSM: sets this close are equal.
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
    const double d2 = (eval_.problem().nodes.positions.col(a) -
                       eval_.problem().nodes.positions.col(b)).squaredNorm();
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
      if (earliest > a_last)
        it = std::lower_bound(it, sorted_angle_.end(), earliest);
      for (; it != sorted_angle_.end() && *it <= hi_angle; ++it) {
        if (++steps_ > max_steps_) return false;  // each candidate looked at is a step
        const int v = order_[static_cast<size_t>(it - sorted_angle_.begin())];
        if (eval_.radius(v) <= t) continue;
        const double w = W(last, v);
        if (w <= t || !PairOk(last, v)) continue;
        bool spaced = true;
        for (int k = 0; k + 1 < d && spaced; ++k) spaced = PairOk(c.nodes[static_cast<size_t>(k)], v);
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
        const int a = c.nodes[static_cast<size_t>(k)], b = c.nodes[static_cast<size_t>((k + 1) % c.m)];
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
    ++tests_;  // every candidate counts towards max_tests_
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
  double r_max_{0};  ///< The largest radius of a node.
  const std::vector<int>& order_;            ///< The evaluator's nodes by angle ...
  const std::vector<double>& sorted_angle_;  ///< ... and their angles.
  int64_t tests_{0};
  int64_t steps_{0};
};

double Ms(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - since).count();
}

Configuration ToConfiguration(const Individual& ind, int n) {
  Configuration c;
  c.nodes.assign(ind.nodes.begin(), ind.nodes.begin() + n);
  c.ssm = ind.ssm;
  c.hand_ok = ind.hand_ok;
  c.closure = ind.closure;
  return c;
}

}  // namespace

ContactQuality EvaluateContacts(const GraspProblem& problem, const std::vector<int>& nodes,
                                double min_epsilon) {
  ValidateProblem(problem);
  core::Points3 pos(3, static_cast<Eigen::Index>(nodes.size()));
  core::Points3 nrm(3, static_cast<Eigen::Index>(nodes.size()));
  std::vector<Eigen::Vector2d> uv(nodes.size());
  const PlaneProjection plane = PlaneProjection::OrthogonalTo(problem.gravity);
  for (size_t i = 0; i < nodes.size(); ++i) {
    core::ThrowInputErrorUnless(nodes[i] >= 0 && nodes[i] < problem.nodes.positions.cols(),
                                "contact node index out of range");
    pos.col(static_cast<Eigen::Index>(i)) = problem.nodes.positions.col(nodes[i]);
    nrm.col(static_cast<Eigen::Index>(i)) = problem.nodes.normals.col(nodes[i]);
    uv[i] = plane.Project(pos.col(static_cast<Eigen::Index>(i)));
  }
  ContactQuality q;
  q.ssm = StaticStabilityMargin(uv, plane.Project(problem.center_of_mass));
  std::vector<double> mu(nodes.size(), problem.mu);
  if (!problem.node_mu.empty())
    for (size_t i = 0; i < nodes.size(); ++i) mu[i] = problem.node_mu[static_cast<size_t>(nodes[i])];
  q.hull = AnalyzeWrenchHull(PrimitiveWrenches(pos, nrm, problem.center_of_mass, mu,
                                               problem.cone_edges, ResolveTorqueScale(problem)));
  q.force_closure = q.hull.force_closure && q.hull.epsilon >= min_epsilon;
  return q;
}

Method ParseMethod(const std::string& text) {
  if (text == "ga") return Method::kGenetic;
  if (text == "random") return Method::kRandom;
  if (text == "exhaustive") return Method::kExhaustive;
  if (text == "exact") return Method::kExact;
  if (text == "auto") return Method::kAuto;
  throw core::InputError("unknown method '" + text +
                         "': use auto, ga, random, exhaustive or exact");
}

std::string ToString(Method method) {
  switch (method) {
    case Method::kGenetic:
      return "ga";
    case Method::kRandom:
      return "random";
    case Method::kExhaustive:
      return "exhaustive";
    case Method::kExact:
      return "exact";
    case Method::kAuto:
      return "auto";
  }
  return "?";
}

PlanResult PlanGrasp(const GraspProblem& problem, const PlannerParams& params) {
  const auto start = std::chrono::steady_clock::now();
  ValidateProblem(problem);
  core::ThrowInputErrorUnless(params.population >= 2 && params.offspring >= 1,
                              "the GA needs a population >= 2 and >= 1 offspring per generation");
  core::ThrowInputErrorUnless(params.max_evaluations >= 0, "the evaluation budget must be >= 0");
  core::ThrowInputErrorUnless(params.method != Method::kRandom || params.max_evaluations > 0,
                              "random search needs an evaluation budget (--evaluations N)");

  Evaluator eval(problem, params.criterion, params.min_epsilon);
  Rng rng(params.seed);
  PlanResult result;
  result.torque_scale = eval.torque_scale();
  Individual best, initial;
  // auto over exact's node limit tries no proof: it is the GA.
  const Method method = params.method == Method::kAuto && eval.node_count() > params.exact_limit
                            ? Method::kGenetic
                            : params.method;
  switch (method) {
    case Method::kGenetic: {
      GeneticSearch ga(eval, params, rng, problem.nodes.positions);
      ga.Run(result, best, initial);
      break;
    }
    case Method::kRandom:
      RandomSearch(eval, params, rng, best, initial);
      break;
    case Method::kExhaustive:
      result.complete = ExhaustiveSearch(eval, params, best, initial);
      result.proven_optimal = result.complete;
      break;
    case Method::kAuto:
    case Method::kExact: {
      if (eval.node_count() > params.exact_limit) {
        std::ostringstream msg;
        msg << "exact search over " << eval.node_count() << " nodes (limit "
            << params.exact_limit << "): use --method ga, or fewer nodes (--spacing)";
        throw core::InputError(msg.str());
      }
      // The incumbent only has to be good, not best: a short GA (without one the bound took
      // longer on plan_bench's closure).
      PlannerParams quick = params;
      quick.population = std::min(params.population, 60);
      quick.offspring = std::min(params.offspring, 30);
      quick.stall_generations = std::min(params.stall_generations, 8);
      GeneticSearch ga(eval, quick, rng, problem.nodes.positions);
      ga.Run(result, best, initial);
      result.times.search = Ms(start);
      const auto bound_start = std::chrono::steady_clock::now();
      const bool automatic = method == Method::kAuto;
      ExactSearch exact(eval, automatic ? params.auto_max_steps : params.exact_max_steps,
                        automatic ? params.auto_max_tests : params.exact_max_tests);
      result.proven_optimal = exact.Run(best);
      result.bound_steps = exact.steps();
      result.times.bound = Ms(bound_start);
      result.complete = result.proven_optimal;
      if (!result.proven_optimal) {
        // The proof gave up: the short GA's incumbent alone would be a weaker answer than the
        // GA's, so the full GA runs too (from the seed, as --method ga would) and the better of
        // the two is returned (not proven): never worse than the GA alone.
        const auto ga_start = std::chrono::steady_clock::now();
        PlanResult full;
        Individual full_best, full_initial;
        Rng full_rng(params.seed);
        GeneticSearch(eval, params, full_rng, problem.nodes.positions)
            .Run(full, full_best, full_initial);
        if (Better(full_best, best)) best = full_best;
        result.generations += full.generations;
        result.fallback_ga = true;
        result.times.search += Ms(ga_start);
      }
      break;
    }
  }
  if (method != Method::kExact && method != Method::kAuto) result.times.search = Ms(start);
  const int n = problem.fingers;
  result.best = ToConfiguration(best, n);
  result.initial = ToConfiguration(initial, n);
  result.evaluations = eval.evaluations();
  result.closure_tests = eval.closure_tests();
  result.margin_tests = eval.margin_tests();

  // Liu's check of the returned grasp: the 6-D wrench hull.
  const auto hull_start = std::chrono::steady_clock::now();
  const core::Points3 pos = eval.Gather(best.nodes, problem.nodes.positions);
  const core::Points3 nrm = eval.Gather(best.nodes, problem.nodes.normals);
  result.hull = AnalyzeWrenchHull(PrimitiveWrenches(pos, nrm, problem.center_of_mass,
                                                    eval.Friction(best.nodes), problem.cone_edges,
                                                    result.torque_scale));
  result.force_closure =
      best.tier == 2 && result.hull.force_closure && result.hull.epsilon >= params.min_epsilon;
  result.times.hull = Ms(hull_start);
  std::ostringstream why;
  if (best.tier == 0) {
    why << "no configuration found within the hand limits (span <= " << problem.hand.max_span
        << " m, spacing >= " << problem.hand.min_spacing << " m"
        << (problem.hand.fingertip_radius > 0 ? ", approach paths apart" : "") << ")";
  } else if (best.tier == 1) {
    why << "no force-closure configuration found in " << result.evaluations
        << " evaluations (mu = " << problem.mu << ", " << n << " fingers)";
  } else if (!result.hull.force_closure) {
    why << "the best configuration fails the wrench-hull check: " << result.hull.reason;
  } else if (result.hull.epsilon < params.min_epsilon) {
    why << "the best configuration is closed only marginally: epsilon " << result.hull.epsilon
        << " is below the minimum " << params.min_epsilon;
  }
  result.reason = why.str();
  const auto forces_start = std::chrono::steady_clock::now();
  if (problem.mass > 0)
    result.forces = SolveFingerForces(pos, nrm, problem.center_of_mass, problem.gravity, problem.mu,
                                      problem.cone_edges, problem.mass);
  result.times.forces = Ms(forces_start);
  result.time_ms = Ms(start);
  return result;
}

bool IsStable(const PlanResult& plan) { return plan.force_closure && plan.best.ssm > 0; }

std::string NoStableGraspReason(const PlanResult& plan) {
  char buf[200];
  std::snprintf(buf, sizeof buf,
                "no stable grasp: the best force-closed contacts leave the centre of mass outside "
                "their support polygon (SSM %.2f mm)",
                1e3 * plan.best.ssm);
  return buf;
}

}  // namespace stablegrasp::grasp
