#include "grasp/genetic.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <unordered_set>
#include <utility>

#include "core/point_grid.h"

namespace stablegrasp::grasp::internal {
namespace {

using core::Rng;

/// Up to `k` nearest nodes of a node (for local mutations), from a uniform grid, each node's
/// found on first use: a GA touches a fraction of 5,000 nodes, and all of them cost ms.
class NearbyNodes {
 public:
  NearbyNodes(const core::Points3& pts, int k)
      : pts_(pts),
        k_(k),
        lo_(pts.rowwise().minCoeff()),
        lists_(static_cast<size_t>(pts.cols())),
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
      : eval_(eval),
        params_(params),
        rng_(rng),
        n_(eval.fingers()),
        pop_size_(std::max(params.population, 2)),
        count_(eval.node_count()) {
    if (params.local_mutation > 0 && params.neighbours > 0)
      nearby_ = std::make_unique<NearbyNodes>(positions, params.neighbours);
  }

  GeneticResult Run() {
    GeneticResult out;
    std::vector<Individual> pop = FirstPopulation(out.initial);
    if (pop.empty()) return out;  // the evaluation budget was spent before this search began
    int stall = 0;
    int generation = 0;
    while (generation < params_.max_generations && stall < params_.stall_generations &&
           !BudgetSpent()) {
      ++generation;
      const Individual before = pop.front();
      NextGeneration(pop);
      const Individual& best = pop.front();
      const bool improved =
          best.tier > before.tier ||
          (best.tier == before.tier && best.ssm > before.ssm + params_.stall_tolerance);
      stall = improved ? 0 : stall + 1;
      out.best_ssm_history.push_back(best.tier == 2 ? best.ssm
                                                    : std::numeric_limits<double>::quiet_NaN());
    }
    out.generations = generation;
    out.best = pop.front();
    return out;
  }

 private:
  /// Random configurations and the seed polygons, sorted best first with a leader that keeps the
  /// margin; `initial` is the first random one.
  std::vector<Individual> FirstPopulation(Individual& initial) {
    std::vector<Individual> pop;
    for (int i = 0; i < pop_size_ && !BudgetSpent(); ++i) {
      Individual ind = RandomIndividual(rng_, n_, count_);
      eval_.Evaluate(ind);
      if (i == 0) initial = ind;
      Admit(ind, pop);
    }
    if (initial.hand_ok) eval_.TestClosure(initial);
    if (params_.seed_polygons > 0) SeedPolygons(pop);
    std::sort(pop.begin(), pop.end(), [](const auto& a, const auto& b) { return Better(a, b); });
    SettleFront(pop);
    return pop;
  }
  /// One generation: offspring bred from the sorted population join it when they are new and
  /// could rank, then the population is sorted again and cut back to its size.
  void NextGeneration(std::vector<Individual>& pop) {
    const Individual& worst = pop.back();
    const bool full = static_cast<int>(pop.size()) >= pop_size_;
    children_.clear();
    for (int c = 0; c < params_.offspring && !BudgetSpent(); ++c) {
      Individual child = Breed(pop);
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
      children_.push_back(child);
    }
    pop.insert(pop.end(), children_.begin(), children_.end());
    std::stable_sort(pop.begin(), pop.end(),
                     [](const auto& x, const auto& y) { return Better(x, y); });
    SettleFront(pop);
    while (static_cast<int>(pop.size()) > pop_size_) {
      members_.erase(pop.back().key);
      pop.pop_back();
    }
  }
  /// A child of two parents picked by tournament: crossed over, mutated, its duplicates redrawn
  /// (not evaluated yet).
  Individual Breed(const std::vector<Individual>& pop) {
    const Individual& a = pop[Tournament(pop.size())];
    const Individual& b = pop[Tournament(pop.size())];
    Individual child = rng_.Uniform() < params_.crossover_rate ? Crossover(a, b) : a;
    if (rng_.Uniform() < params_.mutation_rate || SameSet(child, a) || SameSet(child, b))
      Mutate(child);
    Repair(child, count_);
    return child;
  }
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
        const double a =
            -std::numbers::pi + sector * (j + static_cast<double>(k) / params_.seed_polygons);
        const int v = farthest_near(a);
        ok = v >= 0 &&
             std::find(ind.nodes.begin(), ind.nodes.begin() + j, v) == ind.nodes.begin() + j;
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
  int pop_size_;
  int count_;  ///< Nodes of the problem.
  std::unique_ptr<NearbyNodes> nearby_;
  std::unordered_set<Nodes, KeyHash> members_;
  std::vector<Individual> children_;  ///< A generation's admitted offspring (reused).
};

}  // namespace

GeneticResult RunGenetic(Evaluator& eval, const PlannerParams& params, core::Rng& rng,
                         const core::Points3& positions) {
  return GeneticSearch(eval, params, rng, positions).Run();
}

}  // namespace stablegrasp::grasp::internal
