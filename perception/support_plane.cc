// The support plane under a depth image's points (PCL's RANSAC stays in this file), the points
// above it, and a cell frame measured from the depth alone.

#include <pcl/ModelCoefficients.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <cmath>
#include <numbers>
#include <string>

#include "core/polygon2d.h"
#include "perception/depth_grid.h"
#include "perception/segmentation.h"

namespace stablegrasp::perception {
namespace detail {
namespace {

constexpr double kDeg = std::numbers::pi / 180;

/// The dominant plane, or with a calibrated belt height the dominant one near it when the first
/// lies elsewhere (a floor filling more of the view from far away).
bool FitSupportPlane(const DepthGrid& g, const SegmentationParams& p, Eigen::Vector4d* plane) {
  auto fit = [&](const std::vector<uint8_t>& use, int count) {
    return RansacPlane(Subsample(g.P, use, count, p.plane_sample_points), Eigen::Vector3d::UnitZ(),
                       p.max_plane_tilt_deg * kDeg, p.plane_distance, p.ransac_iterations, plane);
  };
  bool found = fit(g.valid, g.count);
  if (std::isfinite(p.max_plane_offset) &&
      (!found || std::abs(plane->w() / plane->z()) > p.max_plane_offset)) {
    std::vector<uint8_t> near(g.size(), 0);
    int count = 0;
    for (size_t i = 0; i < g.size(); ++i) {
      near[i] = g.valid[i] && std::abs(g.P[i].z()) <= p.max_plane_offset;
      count += near[i];
    }
    found = count >= 3 && fit(near, count);
  }
  return found;
}

std::string NoPlaneReason(const SegmentationParams& p) {
  std::string reason = "no belt plane in view (no near-horizontal plane with enough support";
  if (std::isfinite(p.max_plane_offset))
    reason += " within " + std::to_string(std::lround(1e3 * p.max_plane_offset)) +
              " mm of the belt's calibrated height";
  return reason + ")";
}

/// The plane's own region, as a top-view hull: its connected patches of pixels, each at least
/// region_min_share of the largest (a table's pixels parted by the objects on it are one region;
/// rms and samples, set in `s`, come from the largest patch).
std::vector<Eigen::Vector2d> PlaneRegion(const DepthGrid& g, const Continuity& continuous,
                                         const std::vector<uint8_t>& on_plane,
                                         const SegmentationParams& p, Support& s) {
  const int N = static_cast<int>(g.size()), W = g.width;
  UnionFind uf(N);
  UniteContinuous(g, continuous, uf, [&](size_t i) { return on_plane[i] != 0; });
  std::vector<int> size(static_cast<size_t>(N), 0);
  int best = -1;
  for (int i = 0; i < N; ++i)
    if (on_plane[static_cast<size_t>(i)]) {
      const int r = uf.Find(i);
      if (best < 0 || ++size[static_cast<size_t>(r)] > size[static_cast<size_t>(best)]) best = r;
    }
  const double min_size = best < 0 ? 0.0 : p.region_min_share * size[static_cast<size_t>(best)];
  double ss = 0;
  int count = 0;
  std::vector<Eigen::Vector2d> region;
  for (int i = 0; i < N; ++i) {
    if (!on_plane[static_cast<size_t>(i)]) continue;
    const int r = uf.Find(i);
    const bool sample = ((i % W) & 3) == 0 && ((i / W) & 3) == 0;
    if (sample && r != best && size[static_cast<size_t>(r)] >= min_size)
      region.push_back(g.P[static_cast<size_t>(i)].head<2>());
    if (r != best) continue;
    const double h = s.height[static_cast<size_t>(i)];
    ss += h * h;
    ++count;
    if (sample) {
      region.push_back(g.P[static_cast<size_t>(i)].head<2>());
      s.plane_samples.push_back(static_cast<size_t>(i));
    }
  }
  s.rms = count > 0 ? std::sqrt(ss / count) : 0.0;
  std::vector<Eigen::Vector2d> hull;
  for (int j : core::ConvexHull2D(region)) hull.push_back(region[static_cast<size_t>(j)]);
  return hull;
}

/// The plane region's hull as its edges: each edge's start, direction and the margin times the
/// direction's length, so that a point's test needs no square root.
struct RegionEdges {
  std::vector<Eigen::Vector2d> start, direction;
  std::vector<double> margin;
};

RegionEdges EdgesOf(const std::vector<Eigen::Vector2d>& hull, double margin) {
  RegionEdges e;
  for (size_t k = 0; k < hull.size(); ++k) {
    const Eigen::Vector2d d = hull[(k + 1) % hull.size()] - hull[k];
    e.start.push_back(hull[k]), e.direction.push_back(d), e.margin.push_back(margin * d.norm());
  }
  return e;
}

/// How far `q` lies on the region's side of edge `e` (times the edge's length): below
/// -margin[e] outside the region grown by the margin.
double EdgeSide(const RegionEdges& region, size_t e, const Eigen::Vector2d& q) {
  const Eigen::Vector2d& d = region.direction[e];
  const Eigen::Vector2d r = q - region.start[e];
  return d.x() * r.y() - d.y() * r.x();
}

bool PassesEdges(const RegionEdges& region, const Eigen::Vector2d& q, double slack = 0) {
  for (size_t e = 0; e < region.start.size(); ++e)
    if (EdgeSide(region, e, q) < -region.margin[e] + slack) return false;
  return true;
}

/// The region on a coarse grid of cells, so that most points are answered by their cell: a cell
/// whose four corners pass every edge (with a little slack) lies inside (the region is convex), a
/// cell whose four corners all fail one edge lies outside; points in the other cells, or off the
/// grid, are tested edge by edge.
class RegionGrid {
 public:
  RegionGrid(const std::vector<Eigen::Vector2d>& hull, const SegmentationParams& p)
      : edges_(EdgesOf(hull, p.region_margin)), bounded_(p.bound_by_plane_region && hull.size() >= 3) {
    if (!bounded_) return;
    Eigen::Vector2d lo = hull[0], hi = hull[0];
    for (const auto& v : hull) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
    origin_ = lo.array() - 2 * p.region_margin;
    cell_ = ((hi - lo).array() + 4 * p.region_margin) / kCells;
    if (cell_.minCoeff() <= 0) return;
    cells_.assign(kCells * kCells, kTest);
    for (int cy = 0; cy < kCells; ++cy)
      for (int cx = 0; cx < kCells; ++cx) cells_[cy * kCells + cx] = Classify(cx, cy);
  }
  bool Contains(const Eigen::Vector3d& q) const {
    if (!bounded_) return true;
    const Eigen::Vector2d c = (q.head<2>() - origin_).array() / cell_.array();
    if (!cells_.empty() && c.minCoeff() >= 0 && c.maxCoeff() < kCells) {
      const uint8_t k = cells_[static_cast<int>(c.y()) * kCells + static_cast<int>(c.x())];
      if (k != kTest) return k == kInside;
    }
    return PassesEdges(edges_, q.head<2>());
  }

 private:
  static constexpr int kCells = 64;
  static constexpr uint8_t kOutside = 0, kInside = 1, kTest = 2;
  static constexpr double kSlack = 1e-9;
  uint8_t Classify(int cx, int cy) const {
    Eigen::Vector2d corner[4];
    for (int k = 0; k < 4; ++k)
      corner[k] = origin_ + Eigen::Vector2d(cx + (k & 1), cy + (k >> 1)).cwiseProduct(cell_);
    bool inside = true;
    for (const auto& v : corner) inside = inside && PassesEdges(edges_, v, kSlack);
    if (inside) return kInside;
    for (size_t e = 0; e < edges_.start.size(); ++e) {
      bool all_fail = true;
      for (const auto& v : corner) all_fail = all_fail && EdgeSide(edges_, e, v) < -edges_.margin[e] - kSlack;
      if (all_fail) return kOutside;
    }
    return kTest;
  }
  RegionEdges edges_;
  bool bounded_;
  Eigen::Vector2d origin_{0, 0}, cell_{0, 0};
  std::vector<uint8_t> cells_;
};

/// Whether the plane under point i (its foot, height h below it along the normal) cannot be seen:
/// it falls outside the image, or something in front of it hides it (an object at the image's
/// near edge hides the table it stands on). A foot in plain view is a plane pixel or not.
bool FootHidden(const DepthGrid& g, const Support& s, size_t i) {
  const Eigen::Vector3d foot_K =
      g.X_CK.inverse() * (g.P[i] - static_cast<double>(s.height[i]) * s.plane.head<3>());
  if (foot_K.z() <= 0) return true;
  const Eigen::Vector2d px = g.camera.Project(foot_K);
  const int x = static_cast<int>(std::lround(px.x())), y = static_cast<int>(std::lround(px.y()));
  if (x < 0 || y < 0 || x >= g.width || y >= g.height) return true;
  const size_t j = g.Index(x, y);
  return !g.valid[j] || g.z[j] < foot_K.z() - 0.01 || s.on_plane[j];
}

/// Points above the plane and inside the belt, in connected pieces (continuous depth) of which
/// at least one point lies over the plane's region, or over a part of the plane that cannot be
/// seen: an object overhanging a table's edge, or at the image's near edge, is kept whole; what
/// stands wholly beyond the table is not.
void MarkAbove(const DepthGrid& g, const Continuity& continuous,
               const std::vector<Eigen::Vector2d>& hull, const SegmentationParams& p, Support& s) {
  s.above.assign(g.size(), 0);
  for (size_t i = 0; i < g.size(); ++i) {
    const float h = s.height[i];
    if (!g.valid[i] || h > p.max_height || h < p.min_height) continue;
    if (h < p.min_height_sigmas * p.sensor.Sigma(g.z[i], g.focal)) continue;
    const Eigen::Vector3d& q = g.P[i];
    if (std::abs(q.y()) > p.belt_half_width || std::abs(q.x()) > p.belt_half_length) continue;
    s.above[i] = 1;
  }
  std::vector<uint8_t> in_region(g.size(), 0);
  const RegionGrid region(hull, p);
  bool all_inside = true;
  for (size_t i = 0; i < g.size(); ++i)
    if (s.above[i])
      all_inside &= (in_region[i] = region.Contains(g.P[i]) || FootHidden(g, s, i)) != 0;
  if (!all_inside) {  // keep the pieces with a point inside
    UnionFind uf(static_cast<int>(g.size()));
    UniteContinuous(g, continuous, uf, [&](size_t i) { return s.above[i] != 0; });
    std::vector<uint8_t> inside(g.size(), 0);
    for (size_t i = 0; i < g.size(); ++i)
      if (in_region[i]) inside[static_cast<size_t>(uf.Find(static_cast<int>(i)))] = 1;
    for (size_t i = 0; i < g.size(); ++i)
      if (s.above[i]) s.above[i] = inside[static_cast<size_t>(uf.Find(static_cast<int>(i)))];
  }
  for (size_t i = 0; i < g.size(); ++i) s.candidates += s.above[i];
}

}  // namespace

bool RansacPlane(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& axis,
                 double eps, double distance, int iterations, Eigen::Vector4d* plane) {
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  cloud->reserve(points.size());
  for (const auto& p : points)
    cloud->push_back(pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()),
                                   static_cast<float>(p.z())));
  pcl::SACSegmentation<pcl::PointXYZ> sac;
  sac.setOptimizeCoefficients(true);
  sac.setModelType(pcl::SACMODEL_PERPENDICULAR_PLANE);
  sac.setAxis(axis.cast<float>());
  sac.setEpsAngle(eps);
  sac.setMethodType(pcl::SAC_RANSAC);
  sac.setDistanceThreshold(distance);
  sac.setMaxIterations(iterations);
  sac.setInputCloud(cloud);
  pcl::ModelCoefficients coefficients;
  pcl::PointIndices inliers;
  sac.segment(inliers, coefficients);
  if (coefficients.values.size() != 4 ||
      inliers.indices.size() < std::max<size_t>(30, points.size() / 20))
    return false;
  Eigen::Vector4d q(coefficients.values[0], coefficients.values[1], coefficients.values[2],
                    coefficients.values[3]);
  q /= q.head<3>().norm();
  if (q.head<3>().dot(axis) < 0) q = -q;
  *plane = q;
  return true;
}

std::vector<Eigen::Vector3d> Subsample(const std::vector<Eigen::Vector3d>& points,
                                       const std::vector<uint8_t>& use, int count,
                                       int target) {
  const int stride = std::max(1, count / target);
  std::vector<Eigen::Vector3d> out;
  int k = 0;
  for (size_t i = 0; i < points.size(); ++i)
    if (use[i] && k++ % stride == 0) out.push_back(points[i]);
  return out;
}

Support NoSupport(const DepthGrid& g) {
  Support s;
  s.height.assign(g.size(), 0.0f);
  s.on_plane.assign(g.size(), 0);
  s.above = g.valid;
  s.candidates = g.count;
  return s;
}

Support FindSupport(const DepthGrid& g, const Continuity& continuous,
                    const SegmentationParams& p) {
  Support s;
  if (!FitSupportPlane(g, p, &s.plane)) {
    s.reason = NoPlaneReason(p);
    return s;
  }
  s.found = true;
  const Eigen::Vector3d n = s.plane.head<3>();
  s.height.assign(g.size(), 0.0f);
  std::vector<uint8_t>& on_plane = s.on_plane;
  on_plane.assign(g.size(), 0);
  for (size_t i = 0; i < g.size(); ++i) {
    if (!g.valid[i]) continue;
    s.height[i] = static_cast<float>(n.dot(g.P[i]) + s.plane.w());
    on_plane[i] = std::abs(s.height[i]) <= p.plane_distance ? 1 : 0;
    s.inliers += on_plane[i];
  }
  const std::vector<Eigen::Vector2d> hull = PlaneRegion(g, continuous, on_plane, p, s);
  MarkAbove(g, continuous, hull, p, s);
  if (s.candidates == 0) s.reason = "nothing on the belt";
  return s;
}

}  // namespace detail

PlaneFrame EstimatePlaneFrame(const core::DepthImage& depth, const core::CameraIntrinsics& k,
                              double plane_distance, double max_tilt_deg, int iterations) {
  PlaneFrame out;
  const detail::DepthGrid g = detail::MakeDepthGrid(depth, k);
  if (g.count < 3) {
    out.reason = "no valid depth pixels";
    return out;
  }
  std::vector<Eigen::Vector3d> points(g.size());
  for (size_t i = 0; i < g.size(); ++i) points[i] = static_cast<double>(g.z[i]) * g.rays[i];
  // Normal along -z of the camera: the plane faces it.
  Eigen::Vector4d plane;
  if (!detail::RansacPlane(detail::Subsample(points, g.valid, g.count), -Eigen::Vector3d::UnitZ(),
                           max_tilt_deg * detail::kDeg, plane_distance, iterations, &plane)) {
    out.reason = "no support plane in view (no plane facing the camera with enough support)";
    return out;
  }
  const Eigen::Vector3d n = plane.head<3>();
  if (plane.w() <= 0) {
    out.reason = "the dominant plane passes behind the camera";
    return out;
  }
  for (size_t i = 0; i < g.size(); ++i)
    out.inliers += g.valid[i] && std::abs(n.dot(points[i]) + plane.w()) <= plane_distance ? 1 : 0;
  Eigen::Vector3d x = Eigen::Vector3d::UnitX() - n.x() * n;
  if (x.norm() < 1e-6) x = Eigen::Vector3d::UnitY() - n.y() * n;
  x.normalize();
  Eigen::Matrix3d R_KC;
  R_KC.col(0) = x, R_KC.col(1) = n.cross(x), R_KC.col(2) = n;
  // The origin: where the optical axis meets the plane (n . (t e_z) + d = 0).
  const double t = -plane.w() / n.z();
  core::Pose X_KC = core::Pose::Identity();
  X_KC.linear() = R_KC;
  X_KC.translation() = Eigen::Vector3d(0, 0, t);
  out.X_CK = X_KC.inverse();
  out.found = true;
  return out;
}

}  // namespace stablegrasp::perception
