#include "grasp/baseline_search.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>

#include "core/error.h"

namespace stablegrasp::grasp::internal {
namespace {

int64_t Binomial(int n, int k) {
  long double r = 1;
  for (int i = 1; i <= k; ++i) r = r * (n - k + i) / i;
  return r > 9e18L ? std::numeric_limits<int64_t>::max() : static_cast<int64_t>(std::llround(r));
}

}  // namespace

SearchResult RandomSearch(Evaluator& eval, const PlannerParams& params, core::Rng& rng) {
  SearchResult out;
  Individual& best = out.best;
  for (int64_t e = 0; e < params.max_evaluations; ++e) {
    Individual ind = RandomIndividual(rng, eval.fingers(), eval.node_count());
    eval.Evaluate(ind);
    if (ind.hand_ok && (e == 0 || Better(2, ind.ssm, best))) eval.TestClosure(ind);
    if (ind.tier == 2 && (e == 0 || Better(ind, best))) eval.KeepsMargin(ind);
    if (e == 0) out.initial = ind;
    if (e == 0 || Better(ind, best)) best = ind;
  }
  return out;
}

SearchResult ExhaustiveSearch(Evaluator& eval, const PlannerParams& params) {
  const int n = eval.fingers(), count = eval.node_count();
  const int64_t total = Binomial(count, n);
  if (total > params.exhaustive_limit) {
    std::ostringstream msg;
    msg << "exhaustive search over " << count << " nodes with " << n << " fingers means " << total
        << " configurations (limit " << params.exhaustive_limit
        << "): use --method ga, or fewer nodes (--spacing)";
    throw core::InputError(msg.str());
  }
  SearchResult out;
  Individual& best = out.best;
  std::array<int, kMaxFingers> c{};
  for (int i = 0; i < n; ++i) c[static_cast<size_t>(i)] = i;
  bool first = true;
  while (true) {
    if (params.max_evaluations > 0 && eval.evaluations() >= params.max_evaluations) {
      out.complete = false;
      return out;
    }
    Individual ind;
    ind.nodes.fill(-1);
    std::copy(c.begin(), c.begin() + n, ind.nodes.begin());
    eval.Evaluate(ind);
    if (ind.hand_ok && (first || Better(2, ind.ssm, best))) eval.TestClosure(ind);
    if (ind.tier == 2 && (first || Better(ind, best))) eval.KeepsMargin(ind);
    if (first) out.initial = ind;
    if (first || Better(ind, best)) best = ind;
    first = false;
    int i = n - 1;
    while (i >= 0 && c[static_cast<size_t>(i)] == count - n + i) --i;
    if (i < 0) return out;
    ++c[static_cast<size_t>(i)];
    for (int j = i + 1; j < n; ++j) c[static_cast<size_t>(j)] = c[static_cast<size_t>(j - 1)] + 1;
  }
}

}  // namespace stablegrasp::grasp::internal
