#pragma once
/// @file The common vocabulary every module may include: Eigen types only (ARCHITECTURE.md).

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace stablegrasp::core {

/// Columns are points or vectors in 3-D.
using Points3 = Eigen::Matrix3Xd;

/// A triangle mesh. Units are whatever the producer says (SI metres after import).
struct TriangleMesh {
  Points3 vertices;        ///< 3 x V vertex positions.
  Eigen::Matrix3Xi faces;  ///< 3 x F vertex indices, counter-clockwise seen from outside.
};

/// Oriented points on a surface: the paper's surface nodes.
struct SurfaceNodes {
  Points3 positions;  ///< 3 x N, metres.
  Points3 normals;    ///< 3 x N, outward unit normals.
  int size() const { return static_cast<int>(positions.cols()); }
};

/// A rigid transform X_AB: the pose of frame B in frame A (p_A = X_AB * p_B).
using Pose = Eigen::Isometry3d;

}  // namespace stablegrasp::core
