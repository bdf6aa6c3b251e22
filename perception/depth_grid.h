#pragma once
/// @file Internal to perception (no PCL): a depth image's organised points, the depth-continuity
/// test between pixels that every segmenter shares, the support plane under the points, and a
/// union-find. The public entry points are in segmentation.h.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include "core/camera.h"
#include "core/image.h"
#include "core/types.h"
#include "perception/sensor_profile.h"

namespace stablegrasp::perception {

struct SegmentationParams;

namespace detail {

/// Disjoint sets over 0..n-1 (path halving; the smaller index is the root).
struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(int n) : parent(static_cast<size_t>(n)) {
    std::iota(parent.begin(), parent.end(), 0);
  }
  int Find(int i) {
    while (parent[static_cast<size_t>(i)] != i)
      i = parent[static_cast<size_t>(i)] =
          parent[static_cast<size_t>(parent[static_cast<size_t>(i)])];
    return i;
  }
  void Unite(int a, int b) {
    a = Find(a), b = Find(b);
    if (a != b) parent[static_cast<size_t>(std::max(a, b))] = std::min(a, b);
  }
};

/// The organised points of a depth image: rays through every pixel, the valid depths, and (once
/// ToCell has run) the points in the cell frame.
struct DepthGrid {
  int width{0}, height{0};
  double focal{0};  ///< px, (fx + fy) / 2.
  std::vector<float> z;  ///< m, 0 where invalid.
  std::vector<Eigen::Vector3d> rays;  ///< (x, y, 1) in the camera frame, distortion removed.
  std::vector<uint8_t> valid;
  int count{0};  ///< Valid pixels.
  std::vector<Eigen::Vector3d> P;  ///< Cell frame; valid pixels only.
  core::CameraIntrinsics camera;
  core::Pose X_CK{core::Pose::Identity()};  ///< Set by ToCell.
  size_t size() const { return z.size(); }
  size_t Index(int x, int y) const { return static_cast<size_t>(y) * width + x; }
  /// Fills P with the valid pixels' points in the cell frame.
  void ToCell(const core::Pose& X_CK);
};

/// @throws core::InputError when the image and the intrinsics differ in size.
DepthGrid MakeDepthGrid(const core::DepthImage& depth, const core::CameraIntrinsics& camera);

/// Whether two valid pixels `d` pixels apart see one surface: their depths differ by no more than
/// a surface at the slope limit (seen from the camera) makes over d pixels, plus 4 sigma of the
/// sensor's noise and a quantisation step, at the nearer depth.
class Continuity {
 public:
  Continuity(const DepthGrid& grid, const SensorProfile& sensor, double max_slope_deg);
  bool operator()(size_t a, size_t b, double d) const {
    const float za = grid_->z[a], zb = grid_->z[b];
    const size_t m = za < zb ? a : b;
    return std::abs(za - zb) <= static_cast<float>(d) * slope_step_[m] + noise_tol_[m];
  }
  /// Per pixel: the depth step per pixel of the slope limit and the noise allowance (m).
  const std::vector<float>& slope_step() const { return slope_step_; }
  const std::vector<float>& noise_tolerance() const { return noise_tol_; }

 private:
  const DepthGrid* grid_;
  std::vector<float> slope_step_, noise_tol_;
};

/// Joins every pixel for which `member(i)` holds with its right and lower neighbours that are
/// members too, when their depths are continuous.
template <typename Member>
void UniteContinuous(const DepthGrid& g, const Continuity& continuous, UnionFind& uf,
                     Member&& member) {
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) {
      const size_t i = g.Index(x, y);
      if (!member(i)) continue;
      const size_t W = static_cast<size_t>(g.width);
      if (x + 1 < g.width && member(i + 1) && continuous(i, i + 1, 1))
        uf.Unite(static_cast<int>(i), static_cast<int>(i + 1));
      if (y + 1 < g.height && member(i + W) && continuous(i, i + W, 1))
        uf.Unite(static_cast<int>(i), static_cast<int>(i + W));
    }
}

/// Breadth first over 4-neighbours from the pixels in `queue`: each in-image neighbour j of a
/// queued pixel i that `take(i, j)` claims (returning true) is queued in turn. `queue` ends
/// holding every pixel reached, in the order reached.
template <typename Take>
void SpreadBreadthFirst(const DepthGrid& g, std::vector<size_t>& queue, Take&& take) {
  for (size_t q = 0; q < queue.size(); ++q) {
    const size_t i = queue[q];
    const int x = static_cast<int>(i % static_cast<size_t>(g.width)),
              y = static_cast<int>(i / static_cast<size_t>(g.width));
    for (const auto& [xx, yy] : {std::pair{x - 1, y}, {x + 1, y}, {x, y - 1}, {x, y + 1}}) {
      if (xx < 0 || yy < 0 || xx >= g.width || yy >= g.height) continue;
      const size_t j = g.Index(xx, yy);
      if (take(i, j)) queue.push_back(j);
    }
  }
}

/// Gives the pixels of `member` still unlabelled (label -1: crease pixels no surface reached, a
/// side face seen so steeply that its depth is discontinuous) labels of their own, from `next`
/// on, one per continuous piece: they are seen above the plane and are evidence of an object.
/// Returns the number of labels then in use.
int LabelUnreached(const DepthGrid& g, const Continuity& continuous,
                   const std::vector<uint8_t>& member, std::vector<int>& label, int next);

/// The depth smoothed along rows then columns (5 taps, each over continuous neighbours only), 0
/// where invalid: the crease and normal tests see less of the sensor's quantisation.
std::vector<float> SmoothedDepth(const DepthGrid& grid, const Continuity& continuous);

/// The support plane and the points above it.
struct Support {
  bool found{false};
  std::string reason;  ///< Why there is no plane, or nothing above it; empty otherwise.
  Eigen::Vector4d plane{0, 0, 1, 0};  ///< Cell frame: n . p + d = 0, n up.
  int inliers{0};  ///< Valid pixels within plane_distance of it.
  double rms{0};  ///< m, RMS distance of the plane's largest patch to it.
  std::vector<float> height;  ///< m above the plane, per pixel (0 where invalid).
  std::vector<uint8_t> on_plane;  ///< Valid pixels within plane_distance of it.
  std::vector<size_t> plane_samples;  ///< Every 4th pixel (both axes) of the plane's largest patch.
  std::vector<uint8_t> above;  ///< The points segmentation keeps (above the plane, in its region).
  int candidates{0};  ///< Pixels in `above`.
};

/// The dominant plane within max_plane_tilt of the cell's z (PCL's RANSAC; with a calibrated belt,
/// the dominant one near its height), and the points between min_height and max_height above it,
/// inside the belt and the plane's region. `grid` must have its cell points (ToCell).
Support FindSupport(const DepthGrid& grid, const Continuity& continuous,
                    const SegmentationParams& params);

/// No support plane: every valid point is above "it" (heights 0), found false.
Support NoSupport(const DepthGrid& grid);

/// The dominant plane of `points` with its normal within `eps` (rad) of `axis` (PCL's RANSAC,
/// deterministic), its normal turned along `axis`; false with too little support.
bool RansacPlane(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& axis,
                 double eps, double distance, int iterations, Eigen::Vector4d* plane);

/// An even subsample (about `target`) of the points where `use` is set; `count` of them are.
std::vector<Eigen::Vector3d> Subsample(const std::vector<Eigen::Vector3d>& points,
                                       const std::vector<uint8_t>& use, int count,
                                       int target = 30000);

}  // namespace detail
}  // namespace stablegrasp::perception
