#pragma once
/// @file Internal to the planner: the paper's genetic algorithm over contact sets (section III).

#include <vector>

#include "core/random.h"
#include "core/types.h"
#include "grasp/evaluator.h"
#include "grasp/individual.h"
#include "grasp/planner.h"

namespace stablegrasp::grasp::internal {

struct GeneticResult {
  Individual best;
  Individual initial;  ///< The first random configuration (the paper's red polygon).
  int generations{0};
  std::vector<double> best_ssm_history;  ///< Best feasible SSM per generation (NaN: none).
};

/// Runs the GA of `params` (population, offspring, rates, stall and budget limits) with draws from
/// `rng`; `positions` are the problem's nodes, for the local mutations' neighbours.
GeneticResult RunGenetic(Evaluator& eval, const PlannerParams& params, core::Rng& rng,
                         const core::Points3& positions);

}  // namespace stablegrasp::grasp::internal
