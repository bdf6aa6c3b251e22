#pragma once
/// @file Internal to the planner: the GA's baselines, random search at an evaluation budget and
/// exhaustive search over every combination of nodes.

#include "core/random.h"
#include "grasp/evaluator.h"
#include "grasp/individual.h"
#include "grasp/planner.h"

namespace stablegrasp::grasp::internal {

/// params.max_evaluations configurations drawn uniformly from `rng` (> 0 evaluations).
SearchResult RandomSearch(Evaluator& eval, const PlannerParams& params, core::Rng& rng);

/// Every combination of eval.fingers() nodes in lexicographic order, up to
/// params.max_evaluations (then incomplete).
/// @throws core::InputError when there are more than params.exhaustive_limit combinations.
SearchResult ExhaustiveSearch(Evaluator& eval, const PlannerParams& params);

}  // namespace stablegrasp::grasp::internal
