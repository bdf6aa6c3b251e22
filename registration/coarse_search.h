#pragma once
/// @file The coarse search of the resting-prior registration (internal to registration/): every
/// model in each resting pose whose height and size fit the cluster, on a grid of yaws, scored by
/// the coarse score; the diverse best of each model, then searched finer in yaw and shift.

#include <vector>

#include "core/types.h"
#include "registration/model_library.h"
#include "registration/prior_registration.h"
#include "registration/search_context.h"

namespace stablegrasp::registration {

struct Hypothesis {
  int rest{0};  ///< Index of the resting pose.
  double yaw_deg{0};
  core::Pose X_CO{core::Pose::Identity()};
  double score{0};  ///< The coarse score (Score).
};

/// Sum over points of max(0, 1 - d^2 / tau^2) with d the distance to the posed model, over the
/// point count. When the first third of the points (every third one) scores below `abandon`, the
/// rest is skipped and that third's score returned: such a hypothesis is far behind anyway.
double Score(const core::Points3& pts_C, const LibraryModel& m, const core::Pose& X_CO, double tau,
             double abandon = 0);

struct CoarseSearch {
  /// Per model: the hypotheses kept (KeepDiverse), best grid score first; those that were not far
  /// behind the best (local_search_ratio) searched finer in yaw and shift.
  std::vector<std::vector<Hypothesis>> hypotheses;
  double best_grid{0};     ///< The best grid score of any model.
  double best{0};          ///< The best score of any model after the finer search.
  bool budget_cut{false};  ///< The deadline left resting poses, models or finer searches untried.
};

/// The grid of yaws in each resting pose of every model, then the finer search of the kept
/// hypotheses. Past p.deadline the resting poses and models not searched yet stay untried and the
/// hypotheses so far go on.
CoarseSearch SearchRestingPoses(const PreparedCluster& cluster, const ModelLibrary& library,
                                const PriorRegistrationParams& p);

}  // namespace stablegrasp::registration
