#pragma once
/// @file Pose errors by the BOP definitions (ADD, ADD-S, MSSD, symmetry-aware rotation error) and
/// the one-to-one pairing of estimates with true objects that every recall and gate rests on.
/// Evaluation code: it reads the truth; inference never does.

#include <tuple>
#include <vector>

#include "core/types.h"
#include "geometry/model.h"

namespace stablegrasp::evaluation {

/// About 1,500 of the mesh's vertices (every k-th): the points pose errors are computed over.
core::Points3 PoseErrorPoints(const core::TriangleMesh& mesh);

/// Pose errors of an estimate against the truth, BOP definitions, over `points` of the model
/// (object frame, m) with its symmetries.
struct PoseErrors {
  double rotation_deg{0};  ///< Symmetry-aware.
  double translation_mm{0};
  double add_mm{0}, adds_mm{0}, mssd_mm{0};
  /// The symmetry S (object frame) for which X_truth * S is nearest the estimate (by MSSD).
  core::Pose symmetry{core::Pose::Identity()};
};
PoseErrors ComparePoses(const core::Points3& points, const geometry::Symmetry& symmetry,
                        const core::Pose& X_estimate, const core::Pose& X_truth);

/// One-to-one pairs from `candidates` (distance, a, b), nearest first: per a (of a_count), the b
/// (of b_count) it is paired with, or -1. How `evaluate` and `run` pair estimates with the truth.
std::vector<int> PairNearestFirst(std::vector<std::tuple<double, size_t, size_t>> candidates,
                                  size_t a_count, size_t b_count);

}  // namespace stablegrasp::evaluation
