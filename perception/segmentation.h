#pragma once
/// @file Belt-plane segmentation, clustering and normals of a scan in the cell frame (PCL, confined
/// to segmentation.cc).

#include <string>
#include <vector>

#include "perception/point_cloud.h"

namespace stablegrasp::perception {

struct SegmentationParams {
  double plane_distance{0.004};   ///< m, RANSAC inlier distance to the belt plane.
  double max_plane_tilt_deg{10};  ///< The belt normal may deviate this much from the cell's z.
  int ransac_iterations{300};
  double min_height{0.006};  ///< m, keep points at least this far above the plane (3 sigma of the
                             ///< noise at 1 m) ...
  double max_height{0.25};   ///< ... and at most this far.
  double belt_half_width{0.19};      ///< m, keep |y| below this (inside the rails) ...
  double belt_half_length{0.6};      ///< ... and |x| below this.
  double cluster_tolerance{0.0035};  ///< m, Euclidean clustering distance ...
  /// ... measured with heights scaled by this: products stand apart on the belt seen from above,
  /// while one product's faces at different heights (a cap and its head) stay one cluster.
  double cluster_z_scale{0.1};
  int min_cluster_points{30};
  int max_cluster_points{250000};
  double normal_radius{
      0.005};  ///< m, normal estimation radius (about a quarter of the smallest part).
};

struct Segmentation {
  bool belt_found{false};
  std::string reason;                 ///< Why nothing could be segmented, empty on success.
  Eigen::Vector4d plane{0, 0, 1, 0};  ///< Belt plane in the cell: n . p + d = 0, n up.
  int plane_inliers{0};               ///< Points of the whole cloud within plane_distance.
  std::vector<Cloud> clusters;  ///< Cell frame, normals oriented towards the camera, largest first.
};

/// Finds the belt plane (RANSAC, near-horizontal), keeps the points above it and inside the belt,
/// clusters them and estimates normals. `cloud_C` is in the cell frame; `camera_C` is the camera
/// position there (normals are turned towards it). Expected failures are values with a reason.
Segmentation SegmentScene(const Cloud& cloud_C, const Eigen::Vector3d& camera_C,
                          const SegmentationParams& params = {});

}  // namespace stablegrasp::perception
