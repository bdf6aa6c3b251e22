#pragma once
/// @file Internal to the planner: one configuration as the searches hold it (fixed-size node
/// slots), its fitness order and its identity as a set.

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>

#include "core/random.h"

namespace stablegrasp::grasp::internal {

inline constexpr int kMaxFingers = 5;
using Nodes = std::array<int, kMaxFingers>;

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
inline Nodes SortedKey(const Nodes& nodes, int n) {
  Nodes k = nodes;
  SortSmall(k, n, [](int x, int y) { return x < y; });
  return k;
}

inline bool Better(int tier_a, double ssm_a, const Individual& b) {
  return tier_a != b.tier ? tier_a > b.tier : ssm_a > b.ssm;
}
inline bool Better(const Individual& a, const Individual& b) { return Better(a.tier, a.ssm, b); }

struct KeyHash {
  size_t operator()(const Nodes& k) const {
    uint64_t h = 1469598103934665603ull;
    for (int v : k) h = (h ^ static_cast<uint64_t>(static_cast<uint32_t>(v))) * 1099511628211ull;
    return static_cast<size_t>(h);
  }
};

/// What a search returns.
struct SearchResult {
  Individual best;
  Individual initial;   ///< The first configuration looked at (the paper's red polygon).
  bool complete{true};  ///< False when exhaustive search stopped at the budget.
};

/// Draws `n` distinct nodes uniformly.
inline Individual RandomIndividual(core::Rng& rng, int n, int count) {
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

}  // namespace stablegrasp::grasp::internal
