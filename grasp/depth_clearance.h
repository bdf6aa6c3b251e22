#pragma once
/// @file The fingertips' paths against the measured depth itself: what the model scene (belt,
/// registered products, model-free boxes) does not explain is an obstacle the planner never saw,
/// a foreign item, a wall, a neighbour that segmentation merged or registration missed. A pixel
/// is unexplained when its measured depth is nearer than the model scene's render of that pixel
/// by more than a tolerance; the matter there, and the space it hides down to the modelled
/// surface, is taken as occupied.

#include <vector>

#include "core/camera.h"
#include "core/image.h"
#include "core/types.h"
#include "geometry/raycaster.h"
#include "grasp/accessibility.h"

namespace stablegrasp::grasp {

struct DepthClearanceParams {
  /// m: measured nearer than the model scene by more than this is unexplained (well above the
  /// sensor's noise at the working distance).
  double tolerance{0.006};
  double step{0.0015};  ///< m between samples along each fingertip's path.
  /// A sample counts only when at least this many of the 3 x 3 pixels around its projection are
  /// unexplained: a silhouette a pixel off, or a flying pixel at a depth edge, is not an obstacle.
  int min_pixels{6};
  /// A finger is blocked when at least this many of its path's samples are: one or two stray
  /// samples are not an obstacle; a post the fingertip grazes 1.6 mm deep near its contact gave 5
  /// (RunCli.NoAcceptedGraspMeetsAnObstacleOnlyTheDepthShows), one on its path tens.
  int min_samples{4};
};

struct DepthClearance {
  std::vector<int> blocked_samples;  ///< Per finger, path samples inside unexplained matter.
  int min_samples{1};                ///< As checked with: a finger with this many is blocked.
  int samples{0};                    ///< Path samples tested, all fingers.
  int pixels_rendered{0};            ///< Model-scene pixels cast for the test.
  bool clear() const;
  int first_blocked() const;  ///< The first finger with min_samples blocked; -1 when clear.
};

/// Samples each fingertip's path, the capsule from its centre at the contact (contact + radius *
/// normal) out along `free_path` over approach_distance (its axis and a ring at the fingertip's
/// radius plus its neighbour_clearance) and the cap of the sphere that leads onto the contact,
/// projects the samples into the camera at X_CK and tests them against the measured
/// `depth` and the model scene `model_scene` (cell frame) at those pixels: a sample at or behind
/// unexplained matter, and in front of the modelled surface there, is blocked.
DepthClearance CheckDepthClearance(const core::DepthImage& depth,
                                   const core::CameraIntrinsics& camera, const core::Pose& X_CK,
                                   const geometry::Raycaster& model_scene,
                                   const core::SurfaceNodes& contacts_C,
                                   const core::Points3& free_path,
                                   const FingertipParams& fingertip,
                                   const DepthClearanceParams& params = {});

}  // namespace stablegrasp::grasp
