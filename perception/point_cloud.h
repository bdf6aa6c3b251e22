#pragma once
/// @file Depth images to point clouds (Eigen only; PCL stays inside segmentation.cc).

#include <vector>

#include "core/camera.h"
#include "core/image.h"
#include "core/types.h"

namespace stablegrasp::perception {

/// Points with optional normals, each remembering the depth pixel it came from.
struct Cloud {
  core::Points3 points;     ///< 3 x N, metres, in the frame the name of the variable says.
  core::Points3 normals;    ///< 3 x N unit normals, or empty.
  std::vector<int> pixels;  ///< y * width + x of each point.
  int size() const { return static_cast<int>(points.cols()); }
};

/// @throws core::InputError when the image and the intrinsics differ in size (or the intrinsics
/// are invalid).
void CheckDepthSize(const core::DepthImage& depth, const core::CameraIntrinsics& camera);

/// Back-projects every valid pixel (finite depth > 0) through the intrinsics (distortion removed):
/// the cloud in the camera frame K. @throws core::InputError when the image and intrinsics sizes
/// differ.
Cloud DepthToCloud(const core::DepthImage& depth, const core::CameraIntrinsics& camera);

/// The same points (and normals) in frame A, given X_AB for a cloud in frame B.
Cloud Transform(const Cloud& cloud_B, const core::Pose& X_AB);

/// The points of `cloud` at the given indices.
Cloud Subset(const Cloud& cloud, const std::vector<int>& indices);

/// The points of `a`, then those of `b` (normals only when both have them).
Cloud Concatenate(const Cloud& a, const Cloud& b);

}  // namespace stablegrasp::perception
