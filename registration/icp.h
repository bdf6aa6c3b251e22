#pragma once
/// @file Point-to-plane ICP of a library model to cluster points, with the belt prior's options:
/// planar (x, y and the yaw only) or free, and free with the part kept touching the belt.

#include <Eigen/Core>
#include <optional>

#include "core/process.h"
#include "core/types.h"
#include "registration/model_library.h"

namespace stablegrasp::registration {

struct IcpParams {
  /// m, a cluster point takes the model sample nearest to it within this as its correspondence.
  double max_distance{0.004};
  int iterations{25};  ///< Steps at most.
  /// Only x, y and the yaw move (the part keeps its resting pose on the belt); false frees all six
  /// degrees of freedom.
  bool planar{true};
  /// With `planar`, z moves too (a part standing lower than the plane: its height is only
  /// estimated from its top).
  bool free_height{false};
  /// With it (and not `planar`): the part tilts freely but its lowest sample keeps its height (a
  /// leaning part still touches the belt), and only model samples facing `camera_C` take
  /// correspondences (a cluster point near an edge otherwise pulls at the hidden side).
  bool on_belt{false};
  Eigen::Vector3d camera_C{Eigen::Vector3d::Zero()};  ///< m, the camera's position (on_belt).
  /// Past it no further step starts (the pose so far: each step only improves it).
  std::optional<core::Clock::time_point> deadline{};
};

struct IcpResult {
  core::Pose X_CO{core::Pose::Identity()};  ///< The model's pose (cell frame) after the steps.
  int steps{0};                             ///< Steps taken; 0: the start pose unchanged.
  /// Correspondences of the last step; under 6 ended the search (too few to solve for a motion).
  int correspondences{0};
  bool converged{false};  ///< The last step moved the pose by almost nothing.
};

/// Aligns `model` at `X_CO` to `points_C` (cell frame, belt at z = 0) by point-to-plane ICP
/// (model normals) with small-angle steps about the points' centroid. Steps are damped, so a
/// symmetry's free rotation (a round cap's yaw) stays put instead of making the normal equations
/// singular. A start farther off than `max_distance` finds no correspondences and is returned
/// unchanged (steps = 0).
IcpResult Icp(const core::Points3& points_C, const LibraryModel& model, const core::Pose& X_CO,
              const IcpParams& params = {});

/// m, the height of the lowest sample of `model` posed at X_CO (its contact with the belt at
/// z = 0).
double LowestZ(const LibraryModel& model, const core::Pose& X_CO);

}  // namespace stablegrasp::registration
