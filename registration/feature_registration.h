#pragma once
/// @file Generic 6-DoF global alignment for a part that does not lie in one of its resting poses
/// (leaning on another, caught on a rail): FPFH features matched by PCL's
/// SampleConsensusPrerejective. PCL stays inside feature_registration.cc.

#include <Eigen/Core>

#include <optional>
#include <vector>

#include "core/process.h"
#include "core/types.h"

namespace stablegrasp::registration {

struct FeatureParams {
  double voxel{0.0025};          ///< m, points are thinned to one per voxel before features ...
  double feature_radius{0.012};  ///< ... and FPFH histograms use neighbours within this radius.
};

/// 33-bin FPFH histograms, one column per point.
using FpfhMatrix = Eigen::Matrix<float, 33, Eigen::Dynamic>;

/// Thinned points with their normals and FPFH features (frame as the variable name says).
struct PointFeatures {
  core::Points3 points;
  core::Points3 normals;
  FpfhMatrix fpfh;
  bool empty() const { return points.cols() == 0; }
};

/// Features of points with unit normals (a model's surface samples, or a cluster with the normals
/// the segmentation estimated). Points whose histogram is undefined (too few neighbours) are
/// dropped.
PointFeatures ComputeFeatures(const core::Points3& points, const core::Points3& normals,
                              const FeatureParams& params = {});

struct FeatureAlignParams {
  int iterations{20000};
  int correspondence_randomness{3};  ///< Each sample picks among this many nearest features.
  double similarity_threshold{0.85};  ///< Edge-length ratio for the pre-rejection of a sample.
  double inlier_distance{0.004};      ///< m.
  double min_inlier_fraction{0.3};    ///< Of the model's (visible half of) points.
  int runs{8};  ///< Parts the iterations are split into, each with its own seed.
  /// When set, no part starts after it.
  std::optional<core::Clock::time_point> deadline{};
  unsigned seed{1};                   ///< PCL draws with std::rand: seeded here, so repeatable.
};

struct FeatureAlignment {
  bool converged{false};
  core::Pose X_TS{core::Pose::Identity()};  ///< Source (model) into the target (cluster) frame.
  double inlier_fraction{0};
};

/// Aligns `source` to `target` (RANSAC over feature correspondences, pre-rejected by edge
/// lengths, scored by inliers) in `runs` seeded parts: the converged alignment of each part, for
/// the caller to verify. Not thread-safe: it seeds std::rand.
std::vector<FeatureAlignment> AlignFeatures(const PointFeatures& source,
                                            const PointFeatures& target,
                                            const FeatureAlignParams& params = {});

}  // namespace stablegrasp::registration
