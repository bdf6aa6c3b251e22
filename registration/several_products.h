#pragma once
/// @file Several products in one cluster in any poses (a pile in a bin, products leaning on or
/// lying on each other): found one after another by point pair features, each verified on the
/// points it explains, its points then explained away.

#include <vector>

#include "perception/point_cloud.h"
#include "registration/model_library.h"
#include "registration/prior_registration.h"

namespace stablegrasp::registration {

struct SeveralProductsParams {
  int max_products{12};  ///< Products taken from one cluster at most.
  /// A product is accepted on at least this many points of its own ...
  int min_points{60};
  /// ... and when at least this share of its rendered silhouette is seen (not hidden by what lies
  /// in front of it): a pose mostly hidden is too weakly determined.
  double min_seen{0.5};
  /// ms of work (core::WorkClock) one round may take at most, budget or not: a cluster no
  /// product explains (the belt itself seen in a wrong cell frame) costs a vote per model over
  /// all its points; a round that finds a product earns the next.
  double max_round_work_ms{1500};
};

/// The products of `cluster_C` (cell frame, belt at z = 0), best first: in each round every
/// model's point pair hypotheses (PpfModel::Match) over the points no accepted product explains
/// yet are refined by 6-DoF ICP and evaluated on the points within the inlier distance of the
/// posed model (their fitness, RMSE, and the render's verdict, in which another product in front
/// is no evidence against it: EvaluatePose), with the usual thresholds (Decide) and those of
/// `several`; the verified pose with the most points of its own times its score is accepted and
/// its points leave
/// the cluster. Stops when no pose verifies, fewer than several.min_points points are left, or
/// params.deadline passes (budget_cut). Every result has
/// by_point_pairs; empty when none is found.
struct SeveralProducts {
  std::vector<PriorRegistration> products;
  bool budget_cut{false};  ///< The deadline ended the search.
};
SeveralProducts RegisterSeveralByPointPairs(
    const perception::Cloud& cluster_C, const ModelLibrary& library,
    const Observation& observation, const PriorRegistrationParams& params = {},
    const SeveralProductsParams& several = {});

/// Indices of the points of `cluster_C` that none of the found `products` comes within the inlier
/// distance of (at the cluster's depth).
std::vector<int> UnexplainedPoints(const perception::Cloud& cluster_C, const ModelLibrary& library,
                                   const std::vector<PriorRegistration>& products,
                                   const Observation& observation,
                                   const PriorRegistrationParams& params);

/// How well `products` (found ones of the library) explain `cluster_C` together: the sum over its
/// points of the verification score (PriorRegistration::score) of the first product within the
/// inlier distance (at the cluster's depth), 0 for a point none explains. Two explanations of one
/// cluster compare by it.
double ExplanationScore(const perception::Cloud& cluster_C, const ModelLibrary& library,
                        const std::vector<PriorRegistration>& products,
                        const Observation& observation, const PriorRegistrationParams& params);

}  // namespace stablegrasp::registration
