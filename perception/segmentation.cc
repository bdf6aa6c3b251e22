#include "perception/segmentation.h"

#include <pcl/ModelCoefficients.h>
#include <pcl/features/normal_3d.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <numeric>
#include <stdexcept>
#include <string>

#include "core/error.h"
#include "core/polygon2d.h"

namespace stablegrasp::perception {
namespace {

constexpr double kDeg = std::numbers::pi / 180;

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

/// The dominant plane of `points` whose normal is within `eps` of `axis` (PCL's RANSAC; PCL seeds
/// its generator with a constant, so this is deterministic), normal turned along `axis`.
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

/// An even subsample (about 3 x 10^4) of the valid points: a plane is fixed as well by these.
std::vector<Eigen::Vector3d> Subsample(const std::vector<Eigen::Vector3d>& points,
                                       const std::vector<uint8_t>& valid, int count) {
  const int stride = std::max(1, count / 30000);
  std::vector<Eigen::Vector3d> out;
  int k = 0;
  for (size_t i = 0; i < points.size(); ++i)
    if (valid[i] && k++ % stride == 0) out.push_back(points[i]);
  return out;
}

/// The organised points of a depth image in the camera frame, and which are valid.
struct Grid {
  int width{0}, height{0};
  std::vector<float> z;  ///< m, 0 where invalid.
  std::vector<Eigen::Vector3d> rays;
  std::vector<uint8_t> valid;
  int count{0};
  size_t size() const { return z.size(); }
};

Grid MakeGrid(const core::DepthImage& depth, const core::CameraIntrinsics& k) {
  CheckDepthSize(depth, k);
  Grid g;
  g.width = k.width, g.height = k.height;
  const size_t n = static_cast<size_t>(g.width) * g.height;
  g.z.assign(n, 0.0f), g.valid.assign(n, 0), g.rays.resize(n);
  const bool distorted = k.distorted();
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) {
      const size_t i = static_cast<size_t>(y) * g.width + x;
      const float z = depth.data[i];
      g.rays[i] =
          distorted ? k.Ray({x, y}) : Eigen::Vector3d((x - k.cx) / k.fx, (y - k.cy) / k.fy, 1.0);
      if (std::isfinite(z) && z > 0) g.z[i] = z, g.valid[i] = 1, ++g.count;
    }
  return g;
}

}  // namespace

int MergeClusters(Segmentation& s, int a, int b) {
  const int n = static_cast<int>(s.clusters.size());
  if (a < 0 || b < 0 || a >= n || b >= n || a == b)
    throw std::out_of_range("MergeClusters: clusters " + std::to_string(a) + " and " +
                            std::to_string(b) + " of " + std::to_string(n));
  s.clusters[static_cast<size_t>(a)] =
      Concatenate(s.clusters[static_cast<size_t>(a)], s.clusters[static_cast<size_t>(b)]);
  s.clusters.erase(s.clusters.begin() + b);
  for (Segment& seg : s.segments) {
    if (seg.cluster == b) seg.cluster = a;
    if (seg.cluster > b) --seg.cluster;
  }
  return a < b ? a : a - 1;
}

core::Image<int32_t> ClusterLabels(const Segmentation& s) {
  core::Image<int32_t> out(s.segment_labels.width, s.segment_labels.height, 0);
  for (size_t i = 0; i < out.data.size(); ++i) {
    const int l = s.segment_labels.data[i];
    if (l > 0) out.data[i] = s.segments[static_cast<size_t>(l - 1)].cluster + 1;
  }
  return out;
}

PlaneFrame EstimatePlaneFrame(const core::DepthImage& depth, const core::CameraIntrinsics& k,
                              double plane_distance, double max_tilt_deg, int iterations) {
  PlaneFrame out;
  const Grid g = MakeGrid(depth, k);
  if (g.count < 3) {
    out.reason = "no valid depth pixels";
    return out;
  }
  std::vector<Eigen::Vector3d> points(g.size());
  for (size_t i = 0; i < g.size(); ++i) points[i] = static_cast<double>(g.z[i]) * g.rays[i];
  // Normal along -z of the camera: the plane faces it.
  Eigen::Vector4d plane;
  if (!RansacPlane(Subsample(points, g.valid, g.count), -Eigen::Vector3d::UnitZ(),
                   max_tilt_deg * kDeg, plane_distance, iterations, &plane)) {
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

core::Points3 EstimateNormals(const core::Points3& points, const Eigen::Vector3d& viewpoint,
                              double radius) {
  core::Points3 out(3, points.cols());
  if (points.cols() == 0) return out;
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  cloud->reserve(static_cast<size_t>(points.cols()));
  for (Eigen::Index i = 0; i < points.cols(); ++i)
    cloud->push_back(pcl::PointXYZ(static_cast<float>(points(0, i)),
                                   static_cast<float>(points(1, i)),
                                   static_cast<float>(points(2, i))));
  auto tree = std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>();
  tree->setInputCloud(cloud);
  pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
  ne.setInputCloud(cloud);
  ne.setSearchMethod(tree);
  ne.setRadiusSearch(radius);
  ne.setViewPoint(static_cast<float>(viewpoint.x()), static_cast<float>(viewpoint.y()),
                  static_cast<float>(viewpoint.z()));
  pcl::PointCloud<pcl::Normal> normals;
  ne.compute(normals);
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    const auto& n = normals[static_cast<size_t>(i)];
    const Eigen::Vector3d v(n.normal_x, n.normal_y, n.normal_z);
    out.col(i) = v.allFinite() && v.norm() > 0.5
                     ? v.normalized()
                     : Eigen::Vector3d((viewpoint - points.col(i)).normalized());  // too few
  }
  return out;
}

SegmentationParams ForParts(const PartSizes& parts, SegmentationParams p) {
  if (parts.thinnest > 0) p.min_height = std::min(p.min_height, 0.5 * parts.thinnest);
  if (parts.narrowest > 0) p.crease_arm = std::min(p.crease_arm, 0.5 * parts.narrowest);
  if (parts.smallest_face > 0)
    p.min_segment_area = std::min(p.min_segment_area, 0.25 * parts.smallest_face);
  if (parts.largest > 0) p.max_height = std::max(p.max_height, 1.2 * parts.largest);
  return p;
}

Segmentation SegmentScene(const core::DepthImage& depth, const core::CameraIntrinsics& k,
                          const core::Pose& X_CK, const SegmentationParams& p) {
  Segmentation out;
  const Grid g = MakeGrid(depth, k);
  const int W = g.width, H = g.height;
  const int N = W * H;
  out.segment_labels = core::Image<int32_t>(W, H, 0);
  if (g.count < 3) {
    out.reason = "no valid depth pixels";
    return out;
  }
  const double f = 0.5 * (k.fx + k.fy);
  std::vector<Eigen::Vector3d> P(g.size());  // cell frame
  for (size_t i = 0; i < g.size(); ++i)
    if (g.valid[i]) P[i] = X_CK * (static_cast<double>(g.z[i]) * g.rays[i]);

  // The support plane: the dominant one, or with a calibrated belt height the dominant one near
  // it when the first lies elsewhere (a floor filling more of the view from far away).
  Eigen::Vector4d plane;
  auto fit = [&](const std::vector<uint8_t>& use, int count) {
    return RansacPlane(Subsample(P, use, count), Eigen::Vector3d::UnitZ(),
                       p.max_plane_tilt_deg * kDeg, p.plane_distance, p.ransac_iterations, &plane);
  };
  bool found = fit(g.valid, g.count);
  const bool banded = std::isfinite(p.max_plane_offset);
  if (banded && (!found || std::abs(plane.w() / plane.z()) > p.max_plane_offset)) {
    std::vector<uint8_t> near(g.size(), 0);
    int count = 0;
    for (size_t i = 0; i < g.size(); ++i) {
      near[i] = g.valid[i] && std::abs(P[i].z()) <= p.max_plane_offset;
      count += near[i];
    }
    found = count >= 3 && fit(near, count);
  }
  if (!found) {
    out.reason = "no belt plane in view (no near-horizontal plane with enough support";
    if (banded)
      out.reason += " within " + std::to_string(std::lround(1e3 * p.max_plane_offset)) +
                    " mm of the belt's calibrated height";
    out.reason += ")";
    return out;
  }
  out.plane = plane;
  out.belt_found = true;
  const Eigen::Vector3d n = plane.head<3>();
  std::vector<float> h(g.size(), 0.0f);
  std::vector<uint8_t> on_plane(g.size(), 0);
  for (size_t i = 0; i < g.size(); ++i) {
    if (!g.valid[i]) continue;
    h[i] = static_cast<float>(n.dot(P[i]) + plane.w());
    on_plane[i] = std::abs(h[i]) <= p.plane_distance ? 1 : 0;
    out.plane_inliers += on_plane[i];
  }

  // Depth continuity between pixels `d` apart: a surface steeper than max_surface_slope seen
  // from the camera, or 4 sigma of the noise and a quantisation step, is an edge.
  // Per pixel (at the nearer of the two depths): the step a surface at the slope limit makes per
  // pixel, and the noise allowance.
  const double slope = std::tan(p.max_surface_slope_deg * kDeg);
  std::vector<float> slope_step(g.size(), 0.0f), noise_tol(g.size(), 0.0f);
  for (size_t i = 0; i < g.size(); ++i) {
    if (!g.valid[i]) continue;
    const double z = g.z[i];
    slope_step[i] = static_cast<float>(z / f * slope);
    noise_tol[i] = static_cast<float>(4 * p.sensor.Sigma(z, f) + p.sensor.Step(z, f));
  }
  auto continuous = [&](size_t a, size_t b, double d) {
    const float za = g.z[a], zb = g.z[b];
    const size_t m = za < zb ? a : b;
    return std::abs(za - zb) <= static_cast<float>(d) * slope_step[m] + noise_tol[m];
  };
  // Joins every pixel of `member` with its right and lower neighbours of `member` when their
  // depths are continuous.
  auto unite_continuous = [&](UnionFind& uf, auto&& member) {
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const size_t i = static_cast<size_t>(y) * W + x;
        if (!member(i)) continue;
        if (x + 1 < W && member(i + 1) && continuous(i, i + 1, 1))
          uf.Unite(static_cast<int>(i), static_cast<int>(i + 1));
        if (y + 1 < H && member(i + W) && continuous(i, i + W, 1))
          uf.Unite(static_cast<int>(i), static_cast<int>(i + W));
      }
  };

  // The plane's own region: its largest connected patch of pixels, as a top-view hull.
  std::vector<Eigen::Vector2d> hull;
  std::vector<size_t> plane_samples;  // every 4th pixel of the plane's largest patch
  {
    UnionFind uf(N);
    unite_continuous(uf, [&](size_t i) { return on_plane[i] != 0; });
    std::vector<int> size(static_cast<size_t>(N), 0);
    int best = -1;
    for (int i = 0; i < N; ++i)
      if (on_plane[static_cast<size_t>(i)]) {
        const int r = uf.Find(i);
        if (best < 0 || ++size[static_cast<size_t>(r)] > size[static_cast<size_t>(best)]) best = r;
      }
    double ss = 0;
    int count = 0;
    std::vector<Eigen::Vector2d> region;
    for (int i = 0; i < N; ++i)
      if (on_plane[static_cast<size_t>(i)] && uf.Find(i) == best) {
        ss += static_cast<double>(h[static_cast<size_t>(i)]) * h[static_cast<size_t>(i)];
        ++count;
        if (((i % W) & 3) == 0 && ((i / W) & 3) == 0) {
          region.push_back(P[static_cast<size_t>(i)].head<2>());
          plane_samples.push_back(static_cast<size_t>(i));
        }
      }
    out.plane_rms = count > 0 ? std::sqrt(ss / count) : 0.0;
    for (int j : core::ConvexHull2D(region)) hull.push_back(region[static_cast<size_t>(j)]);
  }
  auto in_region = [&](const Eigen::Vector3d& q) {
    if (!p.bound_by_plane_region || hull.size() < 3) return true;
    for (size_t e = 0; e < hull.size(); ++e) {
      const Eigen::Vector2d a = hull[e], b = hull[(e + 1) % hull.size()], d = b - a;
      const Eigen::Vector2d r = q.head<2>() - a;
      if (d.x() * r.y() - d.y() * r.x() < -p.region_margin * d.norm()) return false;
    }
    return true;
  };

  // Points above the plane, inside the belt and the plane's region.
  std::vector<uint8_t> cand(g.size(), 0);
  int candidates = 0;
  for (size_t i = 0; i < g.size(); ++i) {
    if (!g.valid[i] || h[i] > p.max_height) continue;
    if (h[i] < std::max(p.min_height, p.min_height_sigmas * p.sensor.Sigma(g.z[i], f))) continue;
    const Eigen::Vector3d& q = P[i];
    if (std::abs(q.y()) > p.belt_half_width || std::abs(q.x()) > p.belt_half_length) continue;
    if (!in_region(q)) continue;
    cand[i] = 1, ++candidates;
  }
  if (candidates == 0) {
    out.reason = "nothing on the belt";
    return out;
  }

  // Depth smoothed along rows then columns (5 taps, only over continuous neighbours): the crease
  // test sees less of the sensor's quantisation.
  std::vector<float> zs = g.z;
  {
    std::vector<float> tmp(g.size(), 0.0f);
    for (int pass = 0; pass < 2; ++pass) {
      const int step = pass == 0 ? 1 : W;
      const std::vector<float>& src = pass == 0 ? g.z : tmp;
      std::vector<float>& dst = pass == 0 ? tmp : zs;
      for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
          const size_t i = static_cast<size_t>(y) * W + x;
          if (!g.valid[i]) {
            dst[i] = 0;
            continue;
          }
          double s = 0;
          int c = 0;
          for (int o = -2; o <= 2; ++o) {
            const int xx = pass == 0 ? x + o : x, yy = pass == 0 ? y : y + o;
            if (xx < 0 || yy < 0 || xx >= W || yy >= H) continue;
            const size_t j = i + static_cast<std::ptrdiff_t>(o) * step;
            if (!g.valid[j] || !continuous(i, j, std::abs(o))) continue;
            s += src[j], ++c;
          }
          dst[i] = static_cast<float>(s / c);
        }
    }
  }

  // Concave creases: the smoothed depth behind the chord (in inverse depth) between two points
  // crease_arm away, in any of four directions. `concavity` gives the largest of the four, less
  // noise_scale x crease_ratio x the arm, in `excess`; false when no direction could be tested.
  const int dirs[4][2] = {{1, 0}, {0, 1}, {1, 1}, {1, -1}};
  auto concavity = [&](size_t i, double noise_scale, double* excess) {
    const int x = static_cast<int>(i % static_cast<size_t>(W)),
              y = static_cast<int>(i / static_cast<size_t>(W));
    const double zc = zs[i];
    const int r = std::clamp(static_cast<int>(std::lround(f * p.crease_arm / zc)), 2, 30);
    double worst = -std::numeric_limits<double>::infinity();
    for (const auto& d : dirs) {
      const bool diagonal = d[0] != 0 && d[1] != 0;
      const int rr = diagonal ? std::max(2, static_cast<int>(r / std::sqrt(2.0))) : r;
      const int xa = x - d[0] * rr, ya = y - d[1] * rr, xb = x + d[0] * rr, yb = y + d[1] * rr;
      if (xa < 0 || xb < 0 || xa >= W || xb >= W || ya < 0 || yb < 0 || ya >= H || yb >= H)
        continue;
      const size_t a = static_cast<size_t>(ya) * W + xa, b = static_cast<size_t>(yb) * W + xb;
      const double dist = rr * (diagonal ? std::sqrt(2.0) : 1.0);
      if (!g.valid[a] || !g.valid[b] || !continuous(i, a, dist) || !continuous(i, b, dist))
        continue;
      const double z_chord = 2.0 / (1.0 / zs[a] + 1.0 / zs[b]);
      worst = std::max(worst, zc - z_chord - noise_scale * p.crease_ratio * dist * zc / f);
    }
    *excess = worst;
    return std::isfinite(worst);
  };
  // The test's own noise, measured on the plane (a plane has no crease): the 99th percentile of
  // the statistic there, scaled with the sensor's sigma to each pixel's depth. Where the plane
  // shows too little, the sensor model's allowance.
  double measured = -1, reference_sigma = 1;
  if (p.cut_creases && plane_samples.size() >= 200) {
    std::vector<double> stat, depths;
    for (size_t i : plane_samples) {
      double e = 0;
      if (concavity(i, 0.0, &e)) stat.push_back(e), depths.push_back(zs[i]);
    }
    if (stat.size() >= 200) {
      const size_t q = stat.size() * 99 / 100, m = depths.size() / 2;
      std::nth_element(stat.begin(), stat.begin() + static_cast<std::ptrdiff_t>(q), stat.end());
      std::nth_element(depths.begin(), depths.begin() + static_cast<std::ptrdiff_t>(m),
                       depths.end());
      measured = std::max(stat[q], 2e-4);
      reference_sigma = p.sensor.Sigma(depths[m], f);
    }
  }
  out.crease_noise = measured;
  std::vector<uint8_t> crease(g.size(), 0);
  if (p.cut_creases)
    for (size_t i = 0; i < g.size(); ++i) {
      if (!cand[i]) continue;
      double e = 0;
      if (!concavity(i, 1.0, &e)) continue;
      const double z = g.z[i];
      const double noise = measured > 0
                               ? measured * p.sensor.Sigma(zs[i], f) / reference_sigma
                               : static_cast<float>(2 * p.sensor.Step(z, f) +
                                                    1.2 * p.sensor.Sigma(z, f));
      crease[i] = e > noise ? 1 : 0;
    }
  // Grown by crease_dilation pixels, so that a crease line with a gap still cuts (the breadth-
  // first pass below gives the grown pixels back to the surfaces on either side).
  for (int pass = 0; pass < p.crease_dilation; ++pass) {
    std::vector<uint8_t> grown = crease;
    for (int y = 1; y + 1 < H; ++y)
      for (int x = 1; x + 1 < W; ++x) {
        const size_t i = static_cast<size_t>(y) * W + x;
        if (crease[i] || !cand[i]) continue;
        grown[i] = crease[i - 1] | crease[i + 1] | crease[i - W] | crease[i + W];
      }
    crease.swap(grown);
  }

  // Surfaces: connected continuous pixels off the creases; then the crease pixels join the
  // surface they are reached from first (breadth first, so a crease is shared at its middle).
  // A gap of up to max_gap_px pixels without depth (dropouts at grazing angles and edges) does
  // not part a cluster: surfaces across it whose depths are continuous border on each other (a
  // surface itself ends at the gap: a sensor's shadow beside a box is such a gap too).
  auto across_gap = [&](int x, int y, int dx, int dy, auto&& join) {
    const size_t i = static_cast<size_t>(y) * W + x;
    for (int k = 2; k <= p.max_gap_px + 1; ++k) {
      const int xx = x + k * dx, yy = y + k * dy;
      if (xx >= W || yy >= H) return;
      const size_t j = static_cast<size_t>(yy) * W + xx;
      if (g.valid[j - static_cast<size_t>(dx + dy * W)]) return;  // the gap ended short of j
      if (g.valid[j]) {
        if (continuous(i, j, k)) join(j);
        return;
      }
    }
  };
  std::vector<int> label(g.size(), -1);
  {
    UnionFind uf(N);
    unite_continuous(uf, [&](size_t i) { return cand[i] && !crease[i]; });
    std::vector<size_t> queue;
    queue.reserve(static_cast<size_t>(candidates));
    for (size_t i = 0; i < g.size(); ++i)
      if (cand[i] && !crease[i]) label[i] = uf.Find(static_cast<int>(i)), queue.push_back(i);
    for (size_t q = 0; q < queue.size(); ++q) {
      const size_t i = queue[q];
      const int x = static_cast<int>(i) % W, y = static_cast<int>(i) / W;
      const std::pair<int, int> nb[4] = {{x - 1, y}, {x + 1, y}, {x, y - 1}, {x, y + 1}};
      for (const auto& [xx, yy] : nb) {
        if (xx < 0 || yy < 0 || xx >= W || yy >= H) continue;
        const size_t j = static_cast<size_t>(yy) * W + xx;
        if (!cand[j] || label[j] >= 0 || !continuous(i, j, 1)) continue;
        label[j] = label[i];
        queue.push_back(j);
      }
    }
  }
  // Compact ids, areas and the borders between surfaces.
  auto footprint = [&](size_t i) { return std::pow(g.z[i] / f, 2); };  // m^2 a pixel sees
  int S = 0;
  {
    std::vector<int> ids(g.size(), -1);
    for (size_t i = 0; i < g.size(); ++i) {
      if (label[i] < 0) continue;
      int& id = ids[static_cast<size_t>(label[i])];
      if (id < 0) id = S++;
      label[i] = id;
    }
  }
  std::vector<double> area(static_cast<size_t>(S), 0.0);
  std::map<std::pair<int, int>, int> border;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const size_t i = static_cast<size_t>(y) * W + x;
      const int l = label[i];
      if (l < 0) continue;
      area[static_cast<size_t>(l)] += footprint(i);
      for (const size_t j : {i + 1, i + static_cast<size_t>(W)}) {
        if ((j == i + 1 && x + 1 >= W) || j >= g.size()) continue;
        const int m = label[j];
        if (m >= 0 && m != l && continuous(i, j, 1)) ++border[{std::min(l, m), std::max(l, m)}];
      }
      auto join = [&](size_t j) {
        const int m = label[j];
        if (m >= 0 && m != l) ++border[{std::min(l, m), std::max(l, m)}];
      };
      if (x + 1 < W && !g.valid[i + 1]) across_gap(x, y, 1, 0, join);
      if (y + 1 < H && !g.valid[i + W]) across_gap(x, y, 0, 1, join);
      // Diagonal neighbours border too (a speck at an edge touches its product by a corner).
      if (y + 1 < H)
        for (const int dx : {-1, 1}) {
          if (x + dx < 0 || x + dx >= W) continue;
          const size_t j = i + W + static_cast<size_t>(dx);
          const int m = label[j];
          if (m >= 0 && m != l && continuous(i, j, std::sqrt(2.0))) join(j);
        }
    }
  // Small surfaces join the neighbour they share most border with (smallest first), or go.
  UnionFind segments(S);
  std::vector<uint8_t> dropped(static_cast<size_t>(S), 0);
  {
    std::vector<std::vector<std::pair<int, int>>> neighbours(static_cast<size_t>(S));
    for (const auto& [ab, count] : border) {
      neighbours[static_cast<size_t>(ab.first)].push_back({ab.second, count});
      neighbours[static_cast<size_t>(ab.second)].push_back({ab.first, count});
    }
    std::vector<int> order(static_cast<size_t>(S));
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](int a, int b) {
      return area[static_cast<size_t>(a)] < area[static_cast<size_t>(b)];
    });
    std::vector<double> merged_area = area;
    for (int s : order) {
      if (merged_area[static_cast<size_t>(segments.Find(s))] >= p.min_segment_area) continue;
      int best = -1, best_count = 0;
      for (const auto& [m, count] : neighbours[static_cast<size_t>(s)])
        if (!dropped[static_cast<size_t>(segments.Find(m))] &&
            segments.Find(m) != segments.Find(s) && count > best_count)
          best = m, best_count = count;
      if (best < 0) {  // the whole group is small and isolated
        dropped[static_cast<size_t>(segments.Find(s))] = 1;
        continue;
      }
      const double a = merged_area[static_cast<size_t>(segments.Find(s))] +
                       merged_area[static_cast<size_t>(segments.Find(best))];
      segments.Unite(s, best);
      merged_area[static_cast<size_t>(segments.Find(s))] = a;
    }
  }
  auto is_dropped = [&](int l) { return dropped[static_cast<size_t>(segments.Find(l))] != 0; };
  // Clusters: surfaces that share a continuous border.
  UnionFind clusters(S);
  for (const auto& [ab, count] : border)
    if (!is_dropped(ab.first) && !is_dropped(ab.second)) clusters.Unite(ab.first, ab.second);
  if (!p.cut_creases)  // without creases a surface is a whole cluster
    for (const auto& [ab, count] : border) segments.Unite(ab.first, ab.second);
  // Gather the pixels of every kept cluster and surface.
  std::map<int, std::vector<int>> cluster_pixels;  // by root surface
  for (size_t i = 0; i < g.size(); ++i) {
    const int l = label[i];
    if (l < 0 || is_dropped(l)) continue;
    cluster_pixels[clusters.Find(segments.Find(l))].push_back(static_cast<int>(i));
  }
  std::vector<std::vector<int>> kept;
  for (auto& [root, px] : cluster_pixels) {
    double a = 0;
    for (int i : px) a += footprint(static_cast<size_t>(i));
    if (a < p.min_segment_area || static_cast<int>(px.size()) < p.min_cluster_points) {
      out.small_clusters_dropped++;
      continue;
    }
    kept.push_back(std::move(px));
  }
  std::stable_sort(kept.begin(), kept.end(),
                   [](const auto& a, const auto& b) { return a.size() > b.size(); });
  if (kept.empty()) {
    out.reason = "nothing on the belt";
    return out;
  }

  // Normals (PCL's, a radius search over every point above the plane, turned towards the
  // camera), when asked for: only the feature fallback and model-free grasps use them.
  const Eigen::Vector3d camera_C = X_CK.translation();
  std::vector<Eigen::Vector3d> normal_of(g.size(), Eigen::Vector3d::Zero());
  if (p.compute_normals) {
    std::vector<size_t> above;
    for (size_t i = 0; i < g.size(); ++i)
      if (cand[i]) above.push_back(i);
    core::Points3 pts(3, static_cast<Eigen::Index>(above.size()));
    for (size_t k = 0; k < above.size(); ++k) pts.col(static_cast<Eigen::Index>(k)) = P[above[k]];
    const core::Points3 normals = EstimateNormals(pts, camera_C, p.normal_radius);
    for (size_t k = 0; k < above.size(); ++k)
      normal_of[above[k]] = normals.col(static_cast<Eigen::Index>(k));
  }
  for (size_t c = 0; c < kept.size(); ++c) {
    Cloud cloud;
    const auto& px = kept[c];
    cloud.pixels = px;
    cloud.points.resize(3, static_cast<Eigen::Index>(px.size()));
    if (p.compute_normals) cloud.normals.resize(3, static_cast<Eigen::Index>(px.size()));
    std::map<int, std::vector<int>> surfaces;  // root surface -> indices into px
    for (size_t j = 0; j < px.size(); ++j) {
      const size_t i = static_cast<size_t>(px[j]);
      const auto col = static_cast<Eigen::Index>(j);
      cloud.points.col(col) = P[i];
      if (p.compute_normals) cloud.normals.col(col) = normal_of[i];
      surfaces[segments.Find(label[i])].push_back(static_cast<int>(j));
    }
    std::vector<std::vector<int>> parts;
    for (auto& [root, idx] : surfaces) parts.push_back(std::move(idx));
    std::stable_sort(parts.begin(), parts.end(),
                     [](const auto& a, const auto& b) { return a.size() > b.size(); });
    for (const auto& idx : parts) {
      Segment s;
      s.cluster = static_cast<int>(c);
      s.pixels = static_cast<int>(idx.size());
      std::vector<float> heights;
      for (int j : idx) {
        const size_t i = static_cast<size_t>(px[static_cast<size_t>(j)]);
        s.area += footprint(i);
        s.centroid_C += P[i];
        heights.push_back(h[i]);
        out.segment_labels.data[i] = static_cast<int32_t>(out.segments.size() + 1);
      }
      s.centroid_C /= static_cast<double>(idx.size());
      const size_t q = std::min(heights.size() - 1, heights.size() * 98 / 100);
      std::nth_element(heights.begin(), heights.begin() + static_cast<std::ptrdiff_t>(q),
                       heights.end());
      s.height = heights[q];
      out.segments.push_back(s);
    }
    out.clusters.push_back(std::move(cloud));
  }
  return out;
}

}  // namespace stablegrasp::perception
