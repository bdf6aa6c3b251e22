#pragma once
/// @file Models prepared for registration: surface samples with normals, resting poses and a
/// nearest-neighbour grid, built once per model set.

#include <cstdint>
#include <iosfwd>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "core/types.h"
#include "geometry/raycaster.h"
#include "geometry/model.h"
#include "perception/segmentation.h"
#include "registration/feature_registration.h"
#include "registration/ppf.h"

namespace stablegrasp::registration {

/// Nearest neighbour among points by a dense voxel table: every voxel within `max_distance` of a
/// point holds the point nearest to its centre, so a query is one lookup and one distance. The
/// answer is the nearest point to within the voxel diagonal: its distance exceeds the true nearest
/// distance by at most that (a voxel is 1/1000 of the extent, at least `voxel`).
class NearestGrid {
 public:
  NearestGrid() = default;
  NearestGrid(const core::Points3& points, double max_distance, double voxel = 0.001);
  /// Index of the point found for `q` if it lies within `max_distance` (at most the grid's), or -1;
  /// its squared distance out.
  int Nearest(const Eigen::Vector3d& q, double max_distance, double* squared_distance) const {
    const Eigen::Vector3d g = (q - origin_) / voxel_;
    if (!(g.x() >= 0 && g.y() >= 0 && g.z() >= 0)) return -1;
    const int64_t x = static_cast<int64_t>(g.x()), y = static_cast<int64_t>(g.y()),
                  z = static_cast<int64_t>(g.z());
    if (x >= nx_ || y >= ny_ || z >= nz_) return -1;
    const int j = nearest_[static_cast<size_t>((z * ny_ + y) * nx_ + x)];
    if (j < 0) return -1;
    const double d2 = (points_.col(j) - q).squaredNorm();
    if (d2 > max_distance * max_distance) return -1;
    if (squared_distance != nullptr) *squared_distance = d2;
    return j;
  }
  double voxel() const { return voxel_; }
  /// Binary (de)serialisation for the library cache; Read returns false on a malformed stream.
  void Write(std::ostream& out) const;
  bool Read(std::istream& in);

 private:
  core::Points3 points_;
  Eigen::Vector3d origin_{Eigen::Vector3d::Zero()};
  double voxel_{1};
  int64_t nx_{0}, ny_{0}, nz_{0};
  std::vector<int32_t> nearest_;
};

/// Top-view size of points (m): the largest and the smallest extent over 18 directions (every 10
/// degrees), each between the `trim` and 1 - `trim` quantiles of the projections.
Eigen::Vector2d TopViewSize(const Eigen::Matrix2Xd& xy, double trim = 0);

/// m: samples lower than this above the belt are cut by the segmentation (its min_height; half
/// the thinnest rest's height for a part under 12 mm thick, as perception::ForParts).
inline constexpr double kSeenMinHeight = 0.006;

/// A model lying in one of its resting poses at x = y = yaw = 0 (PlaceOnPlane), as registration
/// uses it for every scan.
struct RestView {
  double top{0};                            ///< m, the highest sample above the belt.
  Eigen::Vector2d size{Eigen::Vector2d::Zero()};  ///< TopViewSize of every third sample.
  core::Points3 seen_points;   ///< Every third sample the segmentation keeps, and ...
  core::Points3 seen_normals;  ///< ... its normal: the camera can see only these.
};

struct LibraryModel {
  int obj_id{0};  ///< BOP id (index + 1).
  std::string name;
  core::SurfaceNodes samples;  ///< Object frame, m.
  std::vector<geometry::RestingPose> resting_poses;
  double diameter{0};  ///< m, bounding-box diagonal (an upper bound of the BOP diameter).
  NearestGrid grid;
  PointFeatures features;  ///< FPFH of the thinned samples (object frame), for the fallback.
  /// The voxel and radius its features used: FeatureParams' for parts up to 100 mm (bounding-box
  /// diagonal), scaled by diameter / 100 mm for larger ones (a cluster's features are computed
  /// with the same for each model).
  FeatureParams feature_params;
  std::vector<RestView> rest_views;  ///< One per resting pose.
  std::unique_ptr<geometry::Raycaster>
      caster;  ///< The mesh in its own frame, for verification renders.
};

class ModelLibrary {
 public:
  /// Samples every model at `spacing` (m); `obj_ids` (default 1, 2, ...) name them. With a
  /// `cache_dir`, the samples and voxel tables (the slow part) are read from
  /// cache_dir/library-<key>.bin when it was written for exactly these meshes and parameters, and
  /// written there otherwise (a cache that cannot be written only costs the time).
  explicit ModelLibrary(const std::vector<geometry::PreparedModel>& models, double spacing = 0.0015,
                        const std::vector<int>& obj_ids = {}, const std::string& cache_dir = {});
  ModelLibrary(const ModelLibrary&) = delete;
  ModelLibrary& operator=(const ModelLibrary&) = delete;
  int size() const { return static_cast<int>(models_.size()); }
  const LibraryModel& model(int i) const { return models_[static_cast<size_t>(i)]; }
  /// The cache file used ("" without a cache) and whether the library came from it.
  const std::string& cache_file() const { return cache_file_; }
  bool from_cache() const { return from_cache_; }
  /// Model i's point pair features (PpfModel of its samples), trained on first use.
  const PpfModel& point_pairs(int i) const;

 private:
  struct PointPairSlot {
    std::once_flag trained;
    std::unique_ptr<PpfModel> model;
  };
  std::vector<LibraryModel> models_;
  mutable std::vector<std::unique_ptr<PointPairSlot>> point_pairs_;
  std::string cache_file_;
  bool from_cache_{false};
};

/// The sizes of the library's parts that segmentation's thresholds follow (perception::ForParts).
perception::PartSizes SizesOf(const ModelLibrary& library);

}  // namespace stablegrasp::registration
