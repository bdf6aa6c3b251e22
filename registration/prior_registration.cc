#include "registration/prior_registration.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>
#include <set>
#include <unordered_map>

#include "core/error.h"
#include "core/process.h"
#include "perception/segmentation.h"
#include "registration/feature_registration.h"
#include "registration/icp.h"

namespace stablegrasp::registration {
namespace {

struct Hypothesis {
  int rest{0};
  double yaw_deg{0};
  core::Pose X_CO{core::Pose::Identity()};
  double score{0};
};

/// Radians between the orientations of two poses.
double Turn(const core::Pose& a, const core::Pose& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
}

/// The turn by `radians` about the unit `axis` through `c` (a point of the frame it acts in).
core::Pose TurnAbout(const Eigen::Vector3d& c, const Eigen::Vector3d& axis, double radians) {
  core::Pose turn = core::Pose::Identity();
  turn.linear() = Eigen::AngleAxisd(radians, axis).toRotationMatrix();
  turn.translation() = c - turn.linear() * c;
  return turn;
}

/// The resting pose of `m` whose face looks most nearly down (cell -z) in X_CO.
int NearestRest(const LibraryModel& m, const core::Pose& X_CO) {
  const Eigen::Vector3d down_O = X_CO.linear().transpose() * Eigen::Vector3d(0, 0, -1);
  int best = -1;
  double best_dot = -2;
  for (size_t i = 0; i < m.resting_poses.size(); ++i)
    if (const double d = m.resting_poses[i].normal_O.dot(down_O); d > best_dot)
      best_dot = d, best = static_cast<int>(i);
  return best;
}

/// Calls `f(q)` for each pixel index q of an image `width` wide within two pixels of `pixel` in x
/// and y (itself included; rows past the bottom are the caller's to reject, by finding nothing
/// there).
template <class F>
void ForNearPixels(int pixel, int width, F&& f) {
  const int px = pixel % width, py = pixel / width;
  for (int dy = -2; dy <= 2; ++dy)
    for (int dx = -2; dx <= 2; ++dx)
      if (px + dx >= 0 && px + dx < width && py + dy >= 0) f((py + dy) * width + px + dx);
}

/// Sum over points of max(0, 1 - d^2 / tau^2) with d the distance to the posed model, over the
/// point count. When the first third of the points (every third one) scores below `abandon`, the
/// rest is skipped and that third's score returned: such a hypothesis is far behind anyway.
double Score(const core::Points3& pts_C, const LibraryModel& m, const core::Pose& X_CO, double tau,
             double abandon = 0) {
  const core::Pose X_OC = X_CO.inverse();
  double s = 0, d2 = 0;
  const Eigen::Index n = pts_C.cols();
  for (Eigen::Index start = 0; start < 3; ++start) {
    for (Eigen::Index i = start; i < n; i += 3)
      if (m.grid.Nearest(X_OC * pts_C.col(i), tau, &d2) >= 0) s += 1 - d2 / (tau * tau);
    if (start == 0 && abandon > 0) {
      const double first = s / static_cast<double>((n + 2) / 3);
      if (first < abandon) return first;
    }
  }
  return s / static_cast<double>(n);
}

/// Grid hypotheses whose first third of the score points scores below this share of the best
/// grid score so far are abandoned (they are cut at local_search_ratio anyway).
constexpr double kAbandonShare = 0.5;

/// m: how much larger than the part's footprint a cluster may look (rim pixels, lateral noise).
constexpr double kSizeTolerance = 0.006;

/// m: parts up to this size (bounding-box diagonal; the catalogue's are 40-90 mm) use the search
/// steps as given; a larger part scales them by its size over this (a 270 mm box: x 2.7), as its
/// first placement from a partial view is off by more.
constexpr double kReferenceSize = 0.1;
double SizeScale(const LibraryModel& m) { return std::max(1.0, m.diameter / kReferenceSize); }

/// A tilted pose replaces the resting one only when its likelihood is higher by this much (noise
/// alone moves the optimum by a fraction of a degree and the score by less).
constexpr double kTiltGain = 0.005;
/// The tilt is searched only for a resting-pose winner with at least this share of min_fitness
/// and at most this multiple of max_contradicted.
constexpr double kTiltMinFitnessShare = 0.9;
constexpr double kTiltMaxContradictedFactor = 3;

/// One point-to-plane step in x and y only (model normals, correspondences within 6 mm, the step
/// at most 6 mm; both scaled by SizeScale).
void ShiftXY(const core::Points3& pts_C, const LibraryModel& m, core::Pose& X_CO) {
  const double reach = 0.006 * SizeScale(m);
  const core::Pose X_OC = X_CO.inverse();
  Eigen::Matrix2d A = Eigen::Matrix2d::Zero();
  Eigen::Vector2d b = Eigen::Vector2d::Zero();
  double d2 = 0;
  for (Eigen::Index i = 0; i < pts_C.cols(); ++i) {
    const int j = m.grid.Nearest(X_OC * pts_C.col(i), reach, &d2);
    if (j < 0) continue;
    const Eigen::Vector3d n = X_CO.linear() * m.samples.normals.col(j);
    A += n.head<2>() * n.head<2>().transpose();
    b += n.head<2>() * n.dot(pts_C.col(i) - X_CO * m.samples.positions.col(j));
  }
  A.diagonal().array() += 1e-3 * A.trace() + 1e-9;  // a flat top constrains nothing sideways
  Eigen::Vector2d t = A.ldlt().solve(b);
  if (!t.allFinite()) return;
  if (t.norm() > reach) t *= reach / t.norm();
  X_CO.translation().head<2>() += t;
}

/// Fitness and RMSE over the whole cluster, verification by rendering, and the score of a pose.
PriorRegistration EvaluatePose(const perception::Cloud& cluster, const std::vector<int>& pixels,
                               const LibraryModel& m, int model, const core::Pose& X,
                               const Observation& obs, const PriorRegistrationParams& p) {
  PriorRegistration e;
  e.model = model;
  e.X_CO = X;
  const core::Pose X_OC = X.inverse();
  int inliers = 0;
  double sse = 0, d2 = 0;
  for (int i = 0; i < cluster.size(); ++i)
    if (m.grid.Nearest(X_OC * cluster.points.col(i), p.inlier_distance, &d2) >= 0)
      ++inliers, sse += d2;
  e.fitness = static_cast<double>(inliers) / cluster.size();
  e.rmse = inliers > 0 ? std::sqrt(sse / inliers) : 1.0;
  const Verification ver = VerifyByRendering(m, X, obs, pixels, p.depth_tolerance, p.sensor);
  e.explained = ver.explained, e.contradicted = ver.contradicted, e.missed = ver.missed;
  e.score = ver.likelihood;
  return e;
}

/// The parameters for a cluster: the inlier distance, depth tolerance and height difference grown
/// to 2, 3 and 3 sigma of the sensor at the cluster's distance from the camera, and the RMSE
/// bound to 1.5 sigma, where that is more.
PriorRegistrationParams AtClusterDepth(PriorRegistrationParams p, const perception::Cloud& cluster,
                                       const Observation& obs) {
  if (cluster.size() == 0) return p;
  const double z = (cluster.points.rowwise().mean() - obs.X_CK.translation()).norm();
  const double sigma = p.sensor.Sigma(z, obs.camera.fx);
  p.inlier_distance = std::max(p.inlier_distance, 2 * sigma);
  p.depth_tolerance = std::max(p.depth_tolerance, 3 * sigma);
  p.max_height_difference = std::max(p.max_height_difference, 3 * sigma);
  p.max_rmse = std::max(p.max_rmse, 1.5 * sigma);
  return p;
}

/// Sets `found` from the thresholds, and the reason when not.
void Decide(PriorRegistration& out, const PriorRegistrationParams& p) {
  out.found = out.model >= 0 && out.fitness >= p.min_fitness && out.explained >= p.min_explained &&
              out.contradicted <= p.max_contradicted && out.missed <= p.max_missed &&
              out.rmse <= p.max_rmse;
  out.reason.clear();
  if (out.model < 0)
    out.reason = "no model fits: none has the cluster's size and height in a resting pose";
  else if (!out.found)
    out.reason = "no model fits: best inlier share " + std::to_string(out.fitness) +
                 ", render explains " + std::to_string(out.explained) + " and contradicts " +
                 std::to_string(out.contradicted) + ", misses " + std::to_string(out.missed) +
                 " of the cluster, RMSE " + std::to_string(1e3 * out.rmse) + " mm";
}

}  // namespace

std::vector<int> ClusterPixels(const perception::Cloud& cluster, const Observation& obs) {
  std::vector<int> out;
  if (static_cast<int>(cluster.pixels.size()) == cluster.size()) {
    out = cluster.pixels;  // the pixels the points came from
  } else {                 // a cloud without pixels: project (pixel centres at integer coordinates)
    const core::Pose X_KC = obs.X_CK.inverse();
    out.reserve(static_cast<size_t>(cluster.size()));
    for (int i = 0; i < cluster.size(); ++i) {
      const Eigen::Vector3d p_K = X_KC * cluster.points.col(i);
      if (p_K.z() <= 0) continue;
      const Eigen::Vector2d uv = obs.camera.Project(p_K);
      const int x = static_cast<int>(std::lround(uv.x())),
                y = static_cast<int>(std::lround(uv.y()));
      if (x >= 0 && y >= 0 && x < obs.camera.width && y < obs.camera.height)
        out.push_back(y * obs.camera.width + x);
    }
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

/// Pixels of the render box compared one by one; a larger box is compared on a coarser grid.
constexpr double kFullBoxPixels = 20000;

Verification VerifyByRendering(const LibraryModel& m, const core::Pose& X_CO,
                               const Observation& obs, const std::vector<int>& cluster_pixels,
                               double tol, const perception::SensorProfile& sensor) {
  Verification v;
  // The render covers the whole posed model (and a margin of belt around it): a model larger than
  // the product it is placed on is contradicted where the belt is seen around that product.
  const core::Pose pose_OK = X_CO.inverse() * obs.X_CK;  // X_OK: a macro of <unistd.h>
  const geometry::PixelBox box =
      geometry::ProjectedBox(obs.camera, pose_OK, m.samples.positions, 3, 4);
  // A large part seen close (a 200 mm box at 1,000 px focal length covers 10^5 pixels) is
  // compared on every s-th pixel in x and y: s = 1 up to kFullBoxPixels pixels, so that one
  // comparison stays a few milliseconds. With s > 1 the lateral jitter is left out (it acts on one
  // pixel's rim, which the coarse grid does not resolve).
  const int full_w = box.x1 - box.x0, full_h = box.y1 - box.y0;
  const int s = std::max(
      1, static_cast<int>(std::ceil(
             std::sqrt(std::max(0.0, static_cast<double>(full_w) * full_h) / kFullBoxPixels))));
  const int box_w = (full_w + s - 1) / s, box_h = (full_h + s - 1) / s;
  const size_t area = static_cast<size_t>(std::max(0, box_w * box_h));
  std::vector<uint8_t> covered(area, 0), in_cluster(area, 0);
  // Predicted depth: the model where it is seen, else the belt (z = 0 in the cell).
  std::vector<float> predicted(area, 0.0f), belt(area, 0.0f);
  geometry::CastPixelBox(
      *m.caster, obs.camera, pose_OK, box,
      [&](int x, int y, const geometry::RayHit& h) {
        const size_t k = static_cast<size_t>((y - box.y0) / s * box_w + (x - box.x0) / s);
        covered[k] = 1;
        predicted[k] = static_cast<float>(h.distance);
      },
      s);
  const Eigen::Matrix3d R_CK = obs.X_CK.linear();
  const double camera_height = obs.X_CK.translation().z();
  for (int by = 0; by < box_h; ++by)
    for (int bx = 0; bx < box_w; ++bx) {
      const size_t k = static_cast<size_t>(by * box_w + bx);
      const double down =
          (R_CK * obs.camera.Ray(Eigen::Vector2d(box.x0 + s * bx, box.y0 + s * by))).z();
      belt[k] = down < -1e-9 ? static_cast<float>(camera_height / -down) : 1e3f;
      if (!covered[k]) predicted[k] = belt[k];
    }
  int missed = 0;
  double on_grid = 0;  // cluster pixels the coarse grid stands for (outside the box: 1 / s^2 each)
  for (const int pixel : cluster_pixels) {
    const int x = pixel % obs.camera.width, y = pixel / obs.camera.width;
    const bool inside = x >= box.x0 && x < box.x1 && y >= box.y0 && y < box.y1;
    const size_t k = static_cast<size_t>((y - box.y0) / s * box_w + (x - box.x0) / s);
    const bool grid = (x - box.x0) % s == 0 && (y - box.y0) % s == 0;
    if (inside && grid) in_cluster[k] = 1;
    on_grid += inside ? (grid ? 1.0 : 0.0) : 1.0 / (s * s);
    if (!(inside && covered[k])) ++missed, v.missed_pixels.push_back(pixel);
  }
  // Lateral jitter: a pixel's sample comes from itself or a 4- or 8-neighbour with these weights.
  const double w0 = sensor.LateralCentreWeight(), w1 = (1 - w0) / 2;
  const double w[3] = {w1, w0, w1};
  constexpr double kCap = 9;  // (3 sigma)^2: the cost of a pixel the prediction cannot explain
  auto cost = [&](double z_obs, double z_pred, double sigma) {
    const double q = (z_obs - z_pred) / sigma;
    return std::min(q * q, kCap);
  };
  int agree = 0, through = 0;
  double gain = 0;
  for (int by = 0; by < box_h; ++by)
    for (int bx = 0; bx < box_w; ++bx) {
      const size_t k = static_cast<size_t>(by * box_w + bx);
      const bool border = bx == 0 || by == 0 || bx == box_w - 1 || by == box_h - 1;
      const double z_obs = obs.depth->at(box.x0 + s * bx, box.y0 + s * by);
      // Likelihood against the bare belt, over pixels whose neighbourhood the model touches.
      if (!border && z_obs > 0) {
        bool near_model = false;
        float lo = predicted[k], hi = predicted[k];
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const size_t j = static_cast<size_t>((by + dy) * box_w + bx + dx);
            near_model |= covered[j] != 0;
            lo = std::min(lo, predicted[j]), hi = std::max(hi, predicted[j]);
          }
        if (near_model) {
          const double sigma = sensor.Sigma(predicted[k], obs.camera.fx);
          // Seen nearer than every prediction and not the cluster's: something else occludes it.
          const bool occluded = !in_cluster[k] && z_obs < lo - 3 * sigma;
          double cost_model = 0;
          if (occluded) {
          } else if (s > 1 || hi - lo < 0.5 * sigma) {  // flat: the jitter changes nothing
            cost_model = cost(z_obs, predicted[k], sigma);
          } else {
            double p = 0;
            for (int dy = -1; dy <= 1; ++dy)
              for (int dx = -1; dx <= 1; ++dx) {
                const double q =
                    (z_obs - predicted[static_cast<size_t>((by + dy) * box_w + bx + dx)]) / sigma;
                p += w[dy + 1] * w[dx + 1] * std::exp(-0.5 * q * q);
              }
            cost_model = std::min(-2 * std::log(std::max(p, 1e-300)), kCap);
          }
          const bool belt_occluded = !in_cluster[k] && z_obs < belt[k] - 3 * sigma;
          gain += (belt_occluded ? 0 : cost(z_obs, belt[k], sigma)) - cost_model;
        }
      }
      // Explained and contradicted over the silhouette's interior (a thin part is mostly rim).
      if (!covered[k] || border || !covered[k - 1] || !covered[k + 1] ||
          !covered[k - static_cast<size_t>(box_w)] || !covered[k + static_cast<size_t>(box_w)])
        continue;
      if (z_obs <= 0) {  // no return (a dark or shiny surface, a shadow): says nothing
        ++v.no_return;
        continue;
      }
      const double residual = z_obs - predicted[k];
      // Seen nearer and not the cluster's: something in front hides the model here (a neighbour,
      // the edge of the plane it stands behind); such a pixel says nothing about the pose.
      if (residual < -tol && !in_cluster[k]) {
        ++v.occluded;
        continue;
      }
      ++v.rendered;
      if (std::abs(residual) <= tol)
        ++agree;
      else if (residual > tol)
        ++through;
    }
  if (v.rendered > 0) {
    v.explained = static_cast<double>(agree) / v.rendered;
    v.contradicted = static_cast<double>(through) / v.rendered;
  }
  if (!cluster_pixels.empty()) {
    const double n = static_cast<double>(cluster_pixels.size());
    v.missed = missed / n;
    // Per cluster pixel on the grid compared (all of them when s = 1).
    v.likelihood = gain / (kCap * (s == 1 ? n : std::max(1.0, on_grid)));
  }
  return v;
}

/// m: how far a feature-aligned pose's lowest point may be from the belt.
constexpr double kBeltContact = 0.003;
/// Points a cluster is thinned to before its features are computed.
constexpr int kFeaturePoints = 4000;
/// Samples of a resting pose's view that place a grid hypothesis at most (more: an even share).
constexpr Eigen::Index kFacingSamples = 4000;
/// Points of a cluster the final ICP steps use at most.
constexpr int kPolishPoints = 4000;
/// The winner's twins (RegisterWithRestingPrior): turned over about horizontal axes this far
/// apart (degrees) ...
constexpr int kTwinAxisStepDeg = 15;
/// ... and the best twin's start: yaws within +- this (degrees) of it in these steps, each with a
/// 3 x 3 grid of shifts of this step (m): 81 renders ...
constexpr int kTwinYawSpanDeg = 8;
constexpr int kTwinYawStepDeg = 2;
constexpr double kTwinShiftStep = 0.0015;
/// ... and it wins when its likelihood is at least this much above the winner's.
constexpr double kTwinMinGain = 0.01;

/// The indices 0, k, 2k, ... of n items with k = max(1, n / most): every item up to `most`, an
/// even share of more (at most twice `most`).
std::vector<Eigen::Index> EvenShare(Eigen::Index n, Eigen::Index most) {
  const Eigen::Index k = std::max<Eigen::Index>(1, n / std::max<Eigen::Index>(1, most));
  std::vector<Eigen::Index> out;
  out.reserve(static_cast<size_t>((n + k - 1) / k));
  for (Eigen::Index i = 0; i < n; i += k) out.push_back(i);
  return out;
}

/// m, the median distance between consecutive points (of a cluster in pixel order: about the
/// pixel footprint), for a normal radius that holds enough neighbours after thinning.
double MedianSpacing(const core::Points3& points) {
  if (points.cols() < 2) return 0;
  std::vector<double> d;
  for (Eigen::Index i = 1; i < points.cols(); ++i)
    d.push_back((points.col(i) - points.col(i - 1)).norm());
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  return d[d.size() / 2];
}
/// The likelihood score a feature-aligned pose needs (a right resting pose scores about 0.8).
constexpr double kFeatureMinScore = 0.7;

PriorRegistration RegisterByFeatures(const perception::Cloud& cluster, const ModelLibrary& library,
                                     const Observation& obs,
                                     const PriorRegistrationParams& params) {
  const PriorRegistrationParams p = AtClusterDepth(params, cluster, obs);
  const auto start = core::Clock::now();
  PriorRegistration out;
  if (cluster.size() < 10) {
    out.by_features = true;
    out.reason = "cluster too small to register";
    return out;
  }
  // Features are computed on voxels of a few millimetres: a dense cluster (a large part, a long
  // focal length) is thinned to about kFeaturePoints evenly first, normals included.
  const std::vector<Eigen::Index> keep = EvenShare(cluster.size(), kFeaturePoints);
  const core::Points3 points = cluster.points(Eigen::all, keep);
  core::Points3 normals;
  if (cluster.normals.cols() == cluster.size()) {
    normals = cluster.normals(Eigen::all, keep);
  } else {
    normals = perception::EstimateNormals(points, obs.X_CK.translation(),
                                          std::max(0.005, 2.5 * MedianSpacing(points)));
    // The histograms that follow take about one to two times what the normals took (both
    // search the same neighbourhoods): started with less time left than twice that, they would
    // end past the deadline and leave nothing to align with.
    const double normals_ms = core::MillisecondsSince(start);
    if (p.deadline &&
        core::Clock::now() + std::chrono::microseconds(static_cast<int64_t>(2e3 * normals_ms)) >
            *p.deadline) {
      out.by_features = true;
      out.budget_cut = true;
      out.reason = "feature alignment not tried: too little of the time budget left";
      out.times.features = core::MillisecondsSince(start);
      return out;
    }
  }
  // The cluster's features with each model's voxel and radius (one set for all the catalogue's).
  std::vector<std::pair<FeatureParams, PointFeatures>> targets;
  targets.reserve(static_cast<size_t>(library.size()));  // references stay valid
  auto target_for = [&](const FeatureParams& fp) -> const PointFeatures& {
    for (const auto& [q, f] : targets)
      if (q.voxel == fp.voxel && q.feature_radius == fp.feature_radius) return f;
    targets.emplace_back(fp, ComputeFeatures(points, normals, fp));
    return targets.back().second;
  };
  const std::vector<int> pixels = ClusterPixels(cluster, obs);
  const double cluster_length = TopViewSize(cluster.points.topRows<2>(), 0.01).x();
  double best = -std::numeric_limits<double>::infinity();
  for (int mi = 0; mi < library.size(); ++mi) {
    if (core::Past(p.deadline)) {
      out.budget_cut = true;  // Decide below leaves it
      break;
    }
    const LibraryModel& m = library.model(mi);
    if (m.features.empty() || cluster_length > m.diameter + kSizeTolerance) continue;
    FeatureAlignParams ap = p.features;
    ap.inlier_distance = p.inlier_distance;
    ap.deadline = p.deadline;
    for (const FeatureAlignment& a : AlignFeatures(m.features, target_for(m.feature_params), ap)) {
      if (core::Past(p.deadline)) {
        out.budget_cut = true;
        break;
      }
      const core::Pose X = Icp(cluster.points, m, a.X_TS,
                               {.max_distance = p.inlier_distance,
                                .iterations = p.icp_iterations,
                                .planar = false,
                                .deadline = p.deadline})
                               .X_CO;
      // A free pose must still be physically there: on the belt (lowest point within a few
      // millimetres of it, not through it).
      const double lowest = LowestZ(m, X);
      if (lowest < -kBeltContact || lowest > kBeltContact) continue;
      PriorRegistration e = EvaluatePose(cluster, pixels, m, mi, X, obs, p);
      if (e.score > best) best = e.score, out = std::move(e);
    }
  }
  out.by_features = true;
  Decide(out, p);
  // Six free degrees fit fragments of other parts more easily: a stricter bar.
  if (out.found && (out.score < kFeatureMinScore || out.missed > 0.5 * p.max_missed)) {
    out.found = false;
    out.reason = "feature alignment's best pose is not convincing (score " +
                 std::to_string(out.score) + ", misses " + std::to_string(out.missed) + ")";
  }
  if (out.model < 0) out.reason = "no model's features align with the cluster";
  out.times = {};
  out.times.features = core::MillisecondsSince(start);
  return out;
}

double TiltDeg(const core::Pose& X, const core::Pose& X0) {
  const Eigen::Vector3d up = (X.linear() * X0.linear().transpose()).col(2);
  return std::acos(std::clamp(up.z(), -1.0, 1.0)) * 180 / std::numbers::pi;
}

core::Pose RefineOnImage(const LibraryModel& m, core::Pose X, const Observation& obs,
                         const std::vector<int>& pixels, const Eigen::Vector3d& centre,
                         const perception::SensorProfile& sensor,
                         std::optional<core::Clock::time_point> deadline, double max_tilt_deg) {
  double best = VerifyByRendering(m, X, obs, pixels, kDepthTolerance, sensor).likelihood;
  const bool tilt = max_tilt_deg > 0;
  const core::Pose X0 = X;
  const Eigen::Vector3d centre_O = m.samples.positions.rowwise().mean();
  const double bottom = tilt ? LowestZ(m, X) : 0;
  // Moves: shifts in x and y, the yaw and, with tilts, turns about four horizontal axes through
  // the part's centre (with the yaw about that centre too).
  std::vector<Eigen::Vector3d> axes{Eigen::Vector3d::UnitZ()};
  if (tilt)
    axes.insert(axes.end(),
                {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(),
                 Eigen::Vector3d(1, 1, 0).normalized(), Eigen::Vector3d(1, -1, 0).normalized()});
  const int directions = 4 + 2 * static_cast<int>(axes.size());
  const int levels = tilt ? 3 : 4;
  double step = 0.002 * SizeScale(m), angle = 2 * std::numbers::pi / 180;
  for (int level = 0; level < levels; ++level, step /= 2, angle /= 2) {
    bool improved = true;
    for (int round = 0; improved && round < 6; ++round) {
      improved = false;
      for (int d = 0; d < directions; ++d) {
        if (core::Past(deadline)) return X;  // the best so far (a render of a large part is ms)
        const double sign = d % 2 == 0 ? 1 : -1;
        core::Pose dX = core::Pose::Identity();
        if (d < 2) {
          dX.translation().x() = sign * step;
        } else if (d < 4) {
          dX.translation().y() = sign * step;
        } else {
          const Eigen::Vector3d c = tilt ? Eigen::Vector3d(X * centre_O) : centre;
          dX = TurnAbout(c, axes[static_cast<size_t>((d - 4) / 2)], sign * angle);
        }
        core::Pose Y = dX * X;
        if (tilt && d >= 4) {
          if (TiltDeg(Y, X0) > max_tilt_deg) continue;
          Y.translation().z() += bottom - LowestZ(m, Y);
        }
        const double l = VerifyByRendering(m, Y, obs, pixels, kDepthTolerance, sensor).likelihood;
        if (l > best) best = l, X = Y, improved = true;
      }
    }
  }
  return X;
}

namespace {

/// The hypotheses of one model that go on to the local search and ICP, best score first, at most
/// refine_candidates: the best yaw of each resting pose first, then the next best yaws at least
/// min_yaw_separation from those kept of the same resting pose (a lying cap seen end to end scores
/// nearly alike both ways round); none turned less than min_view_separation from one kept. A
/// shape's own near-symmetries otherwise fill the candidates with one resting pose and one yaw,
/// and a blob's dozens of near-alike resting poses with one view.
std::vector<Hypothesis> KeepDiverse(std::vector<Hypothesis> hyps,
                                    const PriorRegistrationParams& p) {
  std::stable_sort(hyps.begin(), hyps.end(),
                   [](const auto& a, const auto& b) { return a.score > b.score; });
  const double view_separation = p.min_view_separation_deg * std::numbers::pi / 180;
  std::vector<Hypothesis> kept;
  auto full = [&] { return static_cast<int>(kept.size()) >= p.refine_candidates; };
  auto keep_unless = [&](const Hypothesis& h, auto&& same) {
    const bool alike = std::any_of(kept.begin(), kept.end(), [&](const Hypothesis& q) {
      return same(q) || Turn(q.X_CO, h.X_CO) < view_separation;
    });
    if (!alike) kept.push_back(h);
  };
  for (const Hypothesis& h : hyps) {
    if (full()) break;
    keep_unless(h, [&](const Hypothesis& q) { return q.rest == h.rest; });
  }
  for (const Hypothesis& h : hyps) {
    if (full()) break;
    keep_unless(h, [&](const Hypothesis& q) {
      return q.rest == h.rest &&
             std::abs(std::remainder(q.yaw_deg - h.yaw_deg, 360.0)) < p.min_yaw_separation_deg;
    });
  }
  return kept;
}

}  // namespace

PriorRegistration RegisterWithRestingPrior(const perception::Cloud& cluster,
                                           const ModelLibrary& library, const Observation& obs,
                                           const PriorRegistrationParams& params) {
  const PriorRegistrationParams p = AtClusterDepth(params, cluster, obs);
  core::ThrowInputErrorUnless(p.yaw_step_deg > 0 && p.score_points > 0 && p.icp_points > 0 &&
                                  p.inlier_distance > 0 && p.refine_candidates > 0,
                              "registration needs a positive yaw step, point counts, inlier "
                              "distance and candidate count");
  PriorRegistration out;
  if (cluster.size() < 10) {
    out.reason = "cluster too small to register";
    return out;
  }
  if (core::Past(p.deadline)) {
    out.budget_cut = true;
    out.reason = "not registered: its time budget ran out before the search began";
    return out;
  }
  // Coarse-score subsample.
  const core::Points3 sample =
      cluster.points(Eigen::all, EvenShare(cluster.size(), p.score_points));
  const Eigen::Vector2d centroid = cluster.points.topRows<2>().rowwise().mean();
  const Eigen::Vector3d centroid_C(centroid.x(), centroid.y(), 0);  // on the belt
  const Eigen::Vector3d view_dir =
      (obs.X_CK.translation() - cluster.points.rowwise().mean()).normalized();
  std::vector<double> heights(static_cast<size_t>(cluster.size()));
  for (int i = 0; i < cluster.size(); ++i) heights[static_cast<size_t>(i)] = cluster.points(2, i);
  std::nth_element(heights.begin(),
                   heights.begin() + static_cast<long>(0.98 * (heights.size() - 1)), heights.end());
  const double cluster_top =
      heights[static_cast<size_t>(0.98 * (heights.size() - 1))];  // robust to outliers

  const Eigen::Vector2d cluster_size = TopViewSize(cluster.points.topRows<2>(), 0.01);
  const std::vector<int> pixels = ClusterPixels(cluster, obs);
  // ICP of every hypothesis on at most icp_points points; the chosen pose is polished on all.
  const bool thinned_icp = cluster.size() / std::max(1, p.icp_points) > 1;
  const core::Points3 icp_points =
      cluster.points(Eigen::all, EvenShare(cluster.size(), p.icp_points));
  // The polish (and the 6-DoF refinement) use every point of a cluster up to kPolishPoints, an even
  // share of a denser one (a large part close to a long-focal camera has 10^4-10^5).
  const core::Points3 polish_points =
      cluster.points(Eigen::all, EvenShare(cluster.size(), kPolishPoints));
  // Fitness and RMSE over the whole cluster, verification by rendering, and the score.
  RegistrationTimes times;
  auto evaluate = [&](int mi, const core::Pose& X) {
    const auto t0 = core::Clock::now();
    PriorRegistration e = EvaluatePose(cluster, pixels, library.model(mi), mi, X, obs, p);
    times.verify += core::MillisecondsSince(t0);
    return e;
  };
  auto icp = [&](const core::Points3& pts, const LibraryModel& m, const core::Pose& X,
                 bool planar) {
    const auto t0 = core::Clock::now();
    const core::Pose Y = Icp(pts, m, X,
                             {.max_distance = p.inlier_distance,
                              .iterations = p.icp_iterations,
                              .planar = planar,
                              .free_height = p.sunk,
                              .deadline = p.deadline})
                             .X_CO;
    times.icp += core::MillisecondsSince(t0);
    return Y;
  };
  const auto search_start = core::Clock::now();
  auto expired = [&] { return core::Past(p.deadline); };
  bool cut = false;  // the budget ended a search early
  std::vector<double> best_score(static_cast<size_t>(library.size()), 0.0);
  std::vector<std::vector<Hypothesis>> model_hyps(static_cast<size_t>(library.size()));
  double best_coarse = 0, best_raw = 0;
  for (int mi = 0; mi < library.size() && !cut; ++mi) {
    const LibraryModel& m = library.model(mi);
    std::vector<Hypothesis> hyps;
    const int rests = std::min<int>(p.max_resting_poses, static_cast<int>(m.resting_poses.size()));
    for (int r = 0; r < rests; ++r) {
      // Past the deadline the resting poses and models not searched yet stay untried (a large
      // model's grid alone takes tens of ms); the hypotheses so far go on.
      if (expired()) {
        cut = true;
        break;
      }
      const geometry::RestingPose& rest = m.resting_poses[static_cast<size_t>(r)];
      const RestView& view0 = m.rest_views[static_cast<size_t>(r)];
      // Height prior: the part's top in this resting pose must match the cluster's top.
      // A cluster may lack its top (occluded, or dark and unseen by the sensor): a cluster
      // lower than the part by up to max_top_missing of its height is still tried.
      // Sunk: only a part standing lower than the plane, its top put at the cluster's.
      double sink = 0;
      if (p.sunk) {
        sink = cluster_top - view0.top;
        if (sink > -p.max_height_difference ||
            sink < -std::max(p.max_height_difference, p.max_sink * view0.top))
          continue;
      } else if (cluster_top > view0.top + p.max_height_difference ||
                 cluster_top <
                     view0.top - std::max(p.max_height_difference, p.max_top_missing * view0.top)) {
        continue;
      }
      // The samples the camera may see (which of them face it depends on the yaw).
      const core::Points3& seen_p = view0.seen_points;
      const core::Points3& seen_n = view0.seen_normals;
      const Eigen::Index seen = seen_p.cols();
      if (seen == 0) continue;
      const Eigen::Index seen_stride = std::max<Eigen::Index>(1, seen / kFacingSamples);
      // Size prior: a cluster longer or wider (top view) than the part lying so is not this part
      // (a cluster may be smaller: occluded, or a fragment of it).
      const double size_tolerance = std::max(kSizeTolerance, p.relative_tolerance * m.diameter);
      if (cluster_size.x() > view0.size.x() + size_tolerance ||
          cluster_size.y() > view0.size.y() + size_tolerance)
        continue;
      for (double yaw = 0; yaw < 360; yaw += p.yaw_step_deg) {
        const double a = yaw * std::numbers::pi / 180;
        core::Pose X = geometry::PlaceOnPlane(rest, 0, 0, a);
        X.translation().z() += sink;
        // Put the centroid of the samples facing the camera (at yaw 0, the view turned back by
        // the yaw) over the cluster's centroid.
        const Eigen::Vector3d view = Eigen::AngleAxisd(-a, Eigen::Vector3d::UnitZ()) * view_dir;
        Eigen::Vector2d facing = Eigen::Vector2d::Zero();
        int count = 0;
        // (An even share of the samples of a large model: the centroid is the same.)
        for (Eigen::Index i = 0; i < seen; i += seen_stride)
          if (seen_n.col(i).dot(view) > 0.05) facing += seen_p.col(i).head<2>(), ++count;
        if (count == 0) continue;
        X.translation().head<2>() += centroid - Eigen::Rotation2Dd(a) * (facing / count);
        for (int it = 0; it < p.coarse_shift_iterations; ++it) ShiftXY(sample, m, X);
        hyps.push_back(
            {r, yaw, X, Score(sample, m, X, p.inlier_distance, kAbandonShare * best_raw)});
        best_raw = std::max(best_raw, hyps.back().score);
      }
    }
    model_hyps[static_cast<size_t>(mi)] = KeepDiverse(std::move(hyps), p);
  }
  // The grid placement is off by up to half a yaw step and a few millimetres: search finer yaws and
  // a small grid of shifts for each kept hypothesis that is not far behind the best of any model.
  for (int mi = 0; mi < library.size(); ++mi) {
    const LibraryModel& m = library.model(mi);
    for (Hypothesis& hyp : model_hyps[static_cast<size_t>(mi)]) {
      if (hyp.score < p.local_search_ratio * best_raw) continue;
      if (expired()) {  // the grid placement as it is
        cut = true;
        break;
      }
      // The yaw to within a quarter of the grid step (turning about the cluster's centroid).
      for (double dyaw = p.yaw_step_deg / 2; dyaw >= p.yaw_step_deg / 4; dyaw /= 2) {
        const core::Pose start = hyp.X_CO;
        const double start_yaw = hyp.yaw_deg;
        for (const double sign : {-1.0, 1.0}) {
          const core::Pose X = TurnAbout(centroid_C, Eigen::Vector3d::UnitZ(),
                                         sign * dyaw * std::numbers::pi / 180) *
                               start;
          const double score = Score(sample, m, X, p.inlier_distance);
          if (score > hyp.score)
            hyp.score = score, hyp.X_CO = X, hyp.yaw_deg = start_yaw + sign * dyaw;
        }
      }
      // Coarse to fine: a 3 x 3 grid at shift_step x 2^(shift_levels-1), then halving the step
      // around the best so far.
      for (int level = p.shift_levels - 1; level >= 0; --level) {
        const core::Pose start = hyp.X_CO;
        const double step = p.shift_step * SizeScale(m) * (1 << level);
        for (int ix = -1; ix <= 1; ++ix)
          for (int iy = -1; iy <= 1; ++iy) {
            if (ix == 0 && iy == 0) continue;
            core::Pose X = start;
            X.translation() += Eigen::Vector3d(ix * step, iy * step, 0);
            const double score = Score(sample, m, X, p.inlier_distance);
            if (score > hyp.score) hyp.score = score, hyp.X_CO = X;
          }
      }
      best_coarse = std::max(best_coarse, hyp.score);
    }
  }
  // Only hypotheses that score near the best of all models before ICP are refined.
  times.search = core::MillisecondsSince(search_start);  // the grid and local search so far
  struct Refined {
    double key{0};  ///< Score plus the resting pose's prior.
    PriorRegistration result;
  };
  std::vector<Refined> refined;
  for (int mi = 0; mi < library.size(); ++mi) {
    const LibraryModel& m = library.model(mi);
    for (const Hypothesis& hyp : model_hyps[static_cast<size_t>(mi)]) {
      if (hyp.score < p.refine_score_ratio * best_coarse) continue;
      if (expired()) {
        cut = true;
        break;
      }
      PriorRegistration e = evaluate(mi, icp(icp_points, m, hyp.X_CO, p.planar_icp));
      e.resting_pose = hyp.rest;
      best_score[static_cast<size_t>(mi)] = std::max(best_score[static_cast<size_t>(mi)], e.score);
      // The resting pose's probability breaks near-ties: views that fit about equally well are
      // told apart by how often the part lies that way.
      const double prior =
          p.rest_prior_weight *
          std::log(std::max(1e-4, m.resting_poses[static_cast<size_t>(hyp.rest)].probability));
      refined.push_back({e.score + prior, std::move(e)});
    }
  }
  std::sort(refined.begin(), refined.end(),
            [](const Refined& a, const Refined& b) { return a.key > b.key; });
  // The best few: polished by ICP on every point, then on the image; the best after that wins.
  const size_t finalists =
      std::min(refined.size(), static_cast<size_t>(std::max(1, p.image_refine_candidates)));
  double best = -std::numeric_limits<double>::infinity();
  std::vector<std::pair<double, PriorRegistration>> finished;  // (key, finalist), for alternatives
  for (size_t k = 0; k < finalists; ++k) {
    if (expired()) {  // the best refined hypothesis, evaluated already, when no finalist was
      cut = true;
      if (k == 0) out = refined[0].result;
      break;
    }
    const PriorRegistration& c = refined[k].result;
    const LibraryModel& m = library.model(c.model);
    core::Pose X = c.X_CO;
    if (thinned_icp) X = icp(polish_points, m, X, p.planar_icp);
    const auto refine_start = core::Clock::now();
    if (p.image_refine_candidates > 0)
      X = RefineOnImage(m, X, obs, pixels, centroid_C, p.sensor, p.deadline);
    times.verify += core::MillisecondsSince(refine_start);
    PriorRegistration e = evaluate(c.model, X);
    e.resting_pose = c.resting_pose;
    best_score[static_cast<size_t>(c.model)] =
        std::max(best_score[static_cast<size_t>(c.model)], e.score);
    const double key = e.score + (refined[k].key - c.score);
    finished.emplace_back(key, e);
    if (key > best) best = key, out = std::move(e);
  }
  // The other finalists of the winner's model that the likelihood cannot tell from it: verified,
  // within kAlternativeKeyGap of its key and turned or moved from it (a blob lying upside down,
  // an extrusion turned over).
  for (auto& [key, e] : finished) {
    Decide(e, p);
    if (!e.found || e.model != out.model || key < best - kAlternativeKeyGap) continue;
    const double turn = Turn(e.X_CO, out.X_CO);
    if (turn * 180 / std::numbers::pi > kAlternativeMinTurnDeg ||
        (e.X_CO.translation() - out.X_CO.translation()).norm() > kAlternativeMinShift)
      out.alternatives.push_back(e.X_CO);
  }
  // The winner's twins: a part whose top view nearly repeats itself turned half round (an outline
  // of six spikes, a bracket) or turned over (a mirrored outline) is placed by the grid and the
  // local search in whichever basin the coarse score liked, and ICP cannot turn a flat top by 180
  // degrees. The best twin (below), on a small grid of yaws and shifts round it (the twin's
  // spikes are a few degrees and millimetres off), is refined like a finalist; it wins when it
  // explains the depth better by kTwinMinGain (a smaller gain turned a part over wrongly on a
  // tuned seed), and is an alternative when it nearly does.
  // Only for a winner that passes the thresholds itself: the cluster may hold more than one
  // product, which the split below handles, and a twin that passes them there is a product's pose
  // fitted across two. And without a deadline only: under a time budget its renders and
  // refinement per product cut the other clusters' searches and it lost more than it mended
  // (docs/results.md).
  PriorRegistration winner = out;
  Decide(winner, p);
  if (p.half_turn && !p.deadline && winner.found) {
    const LibraryModel& m = library.model(out.model);
    const auto twin_start = core::Clock::now();
    const Eigen::Vector3d mean_O = m.samples.positions.rowwise().mean();
    // About the vertical through c_C by `deg`, then shifted by `shift`.
    auto turned = [](const Eigen::Vector3d& c_C, double deg, const Eigen::Vector3d& shift) {
      core::Pose turn = TurnAbout(c_C, Eigen::Vector3d::UnitZ(), deg * std::numbers::pi / 180);
      turn.translation() += shift;
      return turn;
    };
    // The twins: the winner turned half round about the vertical through its centroid, and turned
    // over (half round about a horizontal axis through it, every kTwinAxisStepDeg, its lowest
    // point kept where the winner's is: an extrusion lying on its other face shows its outline
    // mirrored, and a mirrored outline can nearly repeat the true one; on tuned touching seeds
    // 310 and 311 the truth was such a twin, 0.03-0.05 above the winner). Each is aligned by ICP
    // to the winner's own samples (the part's best match to itself there: the centre an outline
    // nearly repeats about is not its centroid), and the one that explains the depth best goes
    // on to a grid of yaws and shifts about its centroid.
    const core::Points3 own =
        out.X_CO *
        m.samples.positions(Eigen::all,
                            EvenShare(static_cast<int>(m.samples.positions.cols()), p.icp_points));
    const Eigen::Vector3d c0_C = out.X_CO * mean_O;
    const double low = own.row(2).minCoeff();
    std::vector<core::Pose> starts{turned(c0_C, 180, Eigen::Vector3d::Zero()) * out.X_CO};
    for (int axis = 0; axis < 180; axis += kTwinAxisStepDeg) {
      const double a = axis * std::numbers::pi / 180;
      core::Pose X =
          TurnAbout(c0_C, Eigen::Vector3d(std::cos(a), std::sin(a), 0), std::numbers::pi) *
          out.X_CO;
      X.translation().z() += low - LowestZ(m, X);
      starts.push_back(X);
    }
    core::Pose twin = out.X_CO;
    double twin_score = -std::numeric_limits<double>::infinity();
    for (const core::Pose& X0 : starts) {
      const core::Pose X = icp(own, m, X0, true);
      const double score =
          VerifyByRendering(m, X, obs, pixels, p.depth_tolerance, p.sensor).likelihood;
      if (score > twin_score) twin_score = score, twin = X;
    }
    const Eigen::Vector3d c_C = twin * mean_O;
    core::Pose start = twin;
    double start_score = -std::numeric_limits<double>::infinity();
    for (int dyaw = -kTwinYawSpanDeg; dyaw <= kTwinYawSpanDeg; dyaw += kTwinYawStepDeg)
      for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy) {
          const core::Pose X =
              turned(c_C, dyaw, kTwinShiftStep * Eigen::Vector3d(dx, dy, 0)) * twin;
          const double score =
              VerifyByRendering(m, X, obs, pixels, p.depth_tolerance, p.sensor).likelihood;
          if (score > start_score) start_score = score, start = X;
        }
    times.verify += core::MillisecondsSince(twin_start);
    core::Pose X = icp(icp_points, m, start, p.planar_icp);
    if (p.image_refine_candidates > 0) {
      const auto refine_start = core::Clock::now();
      X = RefineOnImage(m, X, obs, pixels, centroid_C, p.sensor, p.deadline);
      times.verify += core::MillisecondsSince(refine_start);
    }
    PriorRegistration e = evaluate(out.model, X);
    Decide(e, p);
    bool distinct = Turn(e.X_CO, out.X_CO) * 180 / std::numbers::pi > kAlternativeMinTurnDeg;
    for (const core::Pose& a : out.alternatives)
      distinct = distinct && Turn(e.X_CO, a) * 180 / std::numbers::pi > kAlternativeMinTurnDeg;
    if (e.found && distinct && e.score > out.score + kTwinMinGain) {
      e.resting_pose = NearestRest(m, e.X_CO);  // a twin turned over lies on another face
      e.alternatives = std::move(out.alternatives);
      e.alternatives.push_back(out.X_CO);
      best_score[static_cast<size_t>(out.model)] =
          std::max(best_score[static_cast<size_t>(out.model)], e.score);
      out = std::move(e);
    } else if (e.found && distinct && e.score >= out.score - kAlternativeKeyGap) {
      out.alternatives.push_back(e.X_CO);
    }
  }
  // A real part leans a few degrees (on a neighbour, a seam) and a measured plane has an error:
  // the winner is tilted with its lowest point kept on the belt, and the tilted pose is kept when
  // its tilt from the resting pose stays within max_tilt_deg and the likelihood improves.
  // Only a winner near acceptance is tried: a lean moves a part's points by a few millimetres,
  // it does not rescue a pose that leaves most of them unexplained (a touching cluster taken
  // whole, an unknown product), and the search costs a hundred renders.
  const bool near = out.fitness >= kTiltMinFitnessShare * p.min_fitness &&
                    out.contradicted <= kTiltMaxContradictedFactor * p.max_contradicted;
  if (p.max_tilt_deg > 0 && out.model >= 0 && near && !expired()) {
    const LibraryModel& m = library.model(out.model);
    const auto refine_start = core::Clock::now();
    // Point-to-plane ICP on the camera-facing samples tilts it most of the way (kept unless it
    // tilts too far: a lying round part rolls freely about its axis), the image settles it.
    core::Pose Xi = Icp(polish_points, m, out.X_CO,
                        {.max_distance = p.inlier_distance,
                         .iterations = p.icp_iterations,
                         .planar = false,
                         .on_belt = true,
                         .camera_C = obs.X_CK.translation(),
                         .deadline = p.deadline})
                        .X_CO;
    if (TiltDeg(Xi, out.X_CO) > p.max_tilt_deg) Xi = out.X_CO;
    const core::Pose X6 =
        RefineOnImage(m, Xi, obs, pixels, centroid_C, p.sensor, p.deadline, p.max_tilt_deg);
    times.verify += core::MillisecondsSince(refine_start);
    const double tilt = TiltDeg(X6, out.X_CO);
    if (tilt > 0 && tilt <= p.max_tilt_deg) {
      PriorRegistration e = evaluate(out.model, X6);
      if (e.score > out.score + kTiltGain) {
        e.resting_pose = out.resting_pose;
        e.tilt_deg = tilt;
        e.alternatives = std::move(out.alternatives);
        best_score[static_cast<size_t>(out.model)] =
            std::max(best_score[static_cast<size_t>(out.model)], e.score);
        out = std::move(e);
      }
    }
  }
  for (int mi = 0; mi < library.size(); ++mi)
    if (mi != out.model)
      out.runner_up_score = std::max(out.runner_up_score, best_score[static_cast<size_t>(mi)]);
  Decide(out, p);
  out.budget_cut = cut;
  if (cut && !out.found) out.reason += " (the time budget cut the search short)";
  out.times = times;
  return out;
}

namespace {

/// The connected pieces of a cloud from a depth image: points are linked when their pixels are
/// at most two apart (a missing return between them) and the points at most `link` (m). Indices
/// into `c`, largest piece first (ties by first index: deterministic).
std::vector<std::vector<int>> ConnectedPieces(const perception::Cloud& c, const Observation& obs,
                                              double link) {
  const int n = c.size();
  const int width = obs.depth != nullptr ? obs.depth->width : 0;
  std::vector<std::vector<int>> pieces;
  if (n == 0) return pieces;
  if (width <= 0 || static_cast<int>(c.pixels.size()) != n) {  // no pixels: one piece
    std::vector<int> all(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) all[static_cast<size_t>(i)] = i;
    return {all};
  }
  std::unordered_map<int, int> at_pixel;
  for (int i = 0; i < n; ++i) at_pixel.emplace(c.pixels[static_cast<size_t>(i)], i);
  std::vector<int> piece_of(static_cast<size_t>(n), -1);
  for (int seed = 0; seed < n; ++seed) {
    if (piece_of[static_cast<size_t>(seed)] >= 0) continue;
    const int id = static_cast<int>(pieces.size());
    std::vector<int> members{seed}, todo{seed};
    piece_of[static_cast<size_t>(seed)] = id;
    while (!todo.empty()) {
      const int i = todo.back();
      todo.pop_back();
      ForNearPixels(c.pixels[static_cast<size_t>(i)], width, [&](int q) {
        const auto it = at_pixel.find(q);
        if (it == at_pixel.end() || piece_of[static_cast<size_t>(it->second)] >= 0) return;
        if ((c.points.col(it->second) - c.points.col(i)).norm() > link) return;
        piece_of[static_cast<size_t>(it->second)] = id;
        members.push_back(it->second);
        todo.push_back(it->second);
      });
    }
    std::sort(members.begin(), members.end());
    pieces.push_back(std::move(members));
  }
  std::stable_sort(pieces.begin(), pieces.end(),
                   [](const auto& a, const auto& b) { return a.size() > b.size(); });
  return pieces;
}

/// 0 .. n-1 without the sorted indices `without`.
std::vector<int> Complement(int n, const std::vector<int>& without) {
  std::vector<int> out;
  for (int i = 0; i < n; ++i)
    if (!std::binary_search(without.begin(), without.end(), i)) out.push_back(i);
  return out;
}

/// k-means on the xy coordinates, seeded by farthest points (deterministic).
std::vector<std::vector<int>> SplitTopView(const perception::Cloud& c, int k) {
  const int n = c.size();
  std::vector<Eigen::Vector2d> centres{c.points.col(0).head<2>()};
  while (static_cast<int>(centres.size()) < k) {
    int far = 0;
    double best = -1;
    for (int i = 0; i < n; ++i) {
      double d = 1e9;
      for (const auto& m : centres) d = std::min(d, (c.points.col(i).head<2>() - m).squaredNorm());
      if (d > best) best = d, far = i;
    }
    centres.push_back(c.points.col(far).head<2>());
  }
  std::vector<int> label(static_cast<size_t>(n), 0);
  for (int it = 0; it < 20; ++it) {
    for (int i = 0; i < n; ++i) {
      double best = 1e9;
      for (int j = 0; j < k; ++j) {
        const double d =
            (c.points.col(i).head<2>() - centres[static_cast<size_t>(j)]).squaredNorm();
        if (d < best) best = d, label[static_cast<size_t>(i)] = j;
      }
    }
    std::vector<Eigen::Vector2d> sum(static_cast<size_t>(k), Eigen::Vector2d::Zero());
    std::vector<int> count(static_cast<size_t>(k), 0);
    for (int i = 0; i < n; ++i)
      sum[static_cast<size_t>(label[static_cast<size_t>(i)])] += c.points.col(i).head<2>(),
          ++count[static_cast<size_t>(label[static_cast<size_t>(i)])];
    for (int j = 0; j < k; ++j)
      if (count[static_cast<size_t>(j)] > 0)
        centres[static_cast<size_t>(j)] =
            sum[static_cast<size_t>(j)] / count[static_cast<size_t>(j)];
  }
  std::vector<std::vector<int>> parts(static_cast<size_t>(k));
  for (int i = 0; i < n; ++i)
    parts[static_cast<size_t>(label[static_cast<size_t>(i)])].push_back(i);
  return parts;
}

/// Split candidates from the segmentation's surfaces (Observation::surfaces): each surface of
/// `c` with at least `min_points` points, and each union of two surfaces whose pixels come within
/// two of each other. Indices into `c`; none without surfaces or pixels.
std::vector<std::vector<int>> SurfaceParts(const perception::Cloud& c, const Observation& obs,
                                           int min_points) {
  std::vector<std::vector<int>> out;
  const core::Image<int32_t>* labels = obs.surfaces;
  if (labels == nullptr || labels->empty() || static_cast<int>(c.pixels.size()) != c.size())
    return out;
  const int width = labels->width;
  std::map<int32_t, std::vector<int>> by_surface;
  std::unordered_map<int, int32_t> surface_at;  // pixel -> surface, of c's points
  for (int i = 0; i < c.size(); ++i) {
    const int pixel = c.pixels[static_cast<size_t>(i)];
    if (pixel < 0 || static_cast<size_t>(pixel) >= labels->data.size()) continue;
    const int32_t s = labels->data[static_cast<size_t>(pixel)];
    if (s <= 0) continue;
    by_surface[s].push_back(i);
    surface_at.emplace(pixel, s);
  }
  if (by_surface.size() < 2) return out;
  std::set<std::pair<int32_t, int32_t>> touching;
  for (const auto& [pixel, s] : surface_at)
    ForNearPixels(pixel, width, [&, s = s](int q) {
      const auto it = surface_at.find(q);
      if (it != surface_at.end() && it->second > s) touching.emplace(s, it->second);
    });
  for (const auto& [s, idx] : by_surface)
    if (static_cast<int>(idx.size()) >= min_points) out.push_back(idx);
  for (const auto& [a, b] : touching) {
    std::vector<int> both = by_surface[a];
    both.insert(both.end(), by_surface[b].begin(), by_surface[b].end());
    std::sort(both.begin(), both.end());
    if (static_cast<int>(both.size()) >= min_points) out.push_back(std::move(both));
  }
  return out;
}

}  // namespace

std::vector<PriorRegistration> RegisterTouching(const perception::Cloud& cluster,
                                                const ModelLibrary& library, const Observation& obs,
                                                const PriorRegistrationParams& params,
                                                int max_parts) {
  // Every search but one has its parts on the plane.
  PriorRegistrationParams p = AtClusterDepth(params, cluster, obs);
  p.sunk = false;
  RegistrationTimes total;  // of every registration below, shared among the results
  // Each product has max_product_ms: the search until the first product is found (the whole
  // cluster, then its split, then the feature fallback), and then until each next one.
  std::optional<core::Clock::time_point> window;
  auto open_window = [&] {
    if (p.max_product_ms > 0)
      window = core::Clock::now() +
               std::chrono::microseconds(static_cast<int64_t>(1e3 * p.max_product_ms));
  };
  open_window();
  auto deadline = [&] {
    return window && (!p.deadline || *window < *p.deadline) ? window : p.deadline;
  };
  auto limited = [&](PriorRegistrationParams q) {
    q.deadline = deadline();
    return q;
  };
  auto reg = [&](const perception::Cloud& points, const PriorRegistrationParams& q) {
    PriorRegistration r = RegisterWithRestingPrior(points, library, obs, limited(q));
    total += r.times;
    return r;
  };
  auto shared = [&](std::vector<PriorRegistration> results) {
    RegistrationTimes each = total;
    const double n = static_cast<double>(results.size());
    each.search /= n, each.icp /= n, each.verify /= n, each.features /= n;
    for (auto& r : results) r.times = each;
    return results;
  };
  PriorRegistration whole = reg(cluster, p);
  if (whole.found) return shared({whole});
  if (params.max_sink > 0 && !core::Past(deadline())) {
    // A single part standing lower than the plane (its top below its resting poses').
    PriorRegistrationParams sunk = p;
    sunk.sunk = true;
    PriorRegistration lower = reg(cluster, sunk);
    if (lower.found) return shared({lower});
    whole.budget_cut = whole.budget_cut || lower.budget_cut;
  }
  // The parts of a split are registered without the allowance for a missing top: a fragment of
  // an unknown product is lower than most models and, allowed to be, fits pieces of them.
  PriorRegistrationParams split = p;
  split.max_top_missing = 0;
  auto expired = [&] { return core::Past(deadline()); };
  if (expired()) {
    whole.budget_cut = true;
    return shared({whole});
  }
  // What neither a resting pose nor a split explains may be a part that does not lie on the belt
  // (leaning, tilted). Trying this before the split would find such a part whole, but it costs
  // 2.5x the time on touching products (every touching cluster would pay for it).
  auto fallback = [&](const perception::Cloud& points, PriorRegistration& result) {
    if (!p.feature_fallback) return;
    PriorRegistration f = RegisterByFeatures(points, library, obs, limited(p));
    total += f.times;
    if (f.found)
      result = std::move(f);
    else
      result.budget_cut = result.budget_cut || f.budget_cut;
  };
  // Several products: register the best one, remove the points it explains, go on with the rest.
  // A model placed at the centroid of two products fits neither, so the candidates for the next
  // product come from the remaining points and from their top-view k-means parts. Candidates skip
  // the image refinement (there are up to 20 per product); the chosen one's points get it.
  constexpr int kMinPartPoints = 30;
  constexpr double kMinPieceScore = 0.2;
  // The candidates' search is narrower (fewer resting poses, hypotheses and ICP points): it only
  // has to tell which part is a product. On seeds 22 and 32 this kept recall and cut the time by
  // 2.5x.
  PriorRegistrationParams quick = split;
  quick.image_refine_candidates = 0;
  quick.refine_candidates = std::min(p.refine_candidates, 4);
  quick.max_resting_poses = std::min(p.max_resting_poses, 8);
  quick.coarse_shift_iterations = 0;
  quick.icp_points = std::min(p.icp_points, 200);
  quick.max_tilt_deg = 0;  // the chosen one's points get the tilt refinement too
  std::vector<PriorRegistration> found;
  perception::Cloud remaining = cluster;
  // The points of `c` that r's posed model does not come within `reach` of (indices into c).
  auto unexplained_of = [&](const PriorRegistration& r, const perception::Cloud& c, double reach) {
    const core::Pose X_OC = r.X_CO.inverse();
    std::vector<int> rest;
    double d2 = 0;
    for (int i = 0; i < c.size(); ++i)
      if (library.model(r.model).grid.Nearest(X_OC * c.points.col(i), reach, &d2) < 0)
        rest.push_back(i);
    return rest;
  };
  auto unexplained = [&](const PriorRegistration& r) {
    return unexplained_of(r, remaining, 1.5 * p.inlier_distance);
  };
  // The points of `c` whose pixels r's render covers (indices into c): without the few pixels of
  // a neighbour's fringe that a part or piece holds, which fail `missed` on a small product. All
  // of them without pixels.
  auto covered = [&](const perception::Cloud& c, const PriorRegistration& r) {
    if (static_cast<int>(c.pixels.size()) != c.size()) return Complement(c.size(), {});
    const Verification v = VerifyByRendering(library.model(r.model), r.X_CO, obs,
                                             ClusterPixels(c, obs), p.depth_tolerance, p.sensor);
    std::vector<int> missed = v.missed_pixels;
    std::sort(missed.begin(), missed.end());
    std::vector<int> out;
    for (int i = 0; i < c.size(); ++i)
      if (!std::binary_search(missed.begin(), missed.end(), c.pixels[static_cast<size_t>(i)]))
        out.push_back(i);
    return out;
  };
  // A candidate whose pose explains the depth well (likelihood kTrimScore or more) and fails by
  // missing a little of its part only (at most twice max_missed) is tried again on the points its
  // render covers.
  constexpr double kTrimScore = 0.5;
  auto trimmable = [&](const PriorRegistration& r) {
    return !r.found && r.model >= 0 && r.score >= kTrimScore && r.missed > p.max_missed &&
           r.missed <= 2 * p.max_missed && r.fitness >= p.min_fitness &&
           r.contradicted <= p.max_contradicted && r.explained >= p.min_explained;
  };
  bool cut = false;
  while (static_cast<int>(found.size()) < max_parts && remaining.size() >= kMinPartPoints) {
    if (expired()) {
      cut = true;
      break;
    }
    std::vector<PriorRegistration> candidates;
    std::vector<std::vector<int>> candidate_points;  // indices into `remaining`; empty: all
    auto candidate = [&](std::vector<int> idx) {     // a part of `remaining`, quickly registered
      candidates.push_back(reg(perception::Subset(remaining, idx), quick));
      candidate_points.push_back(std::move(idx));
    };
    if (!found.empty()) {
      candidates.push_back(reg(remaining, quick));
      candidate_points.emplace_back();
    }
    for (int k = 2; k <= max_parts; ++k) {
      if (remaining.size() < 2 * k * kMinPartPoints) break;
      if (expired()) {  // the candidates so far compete
        cut = true;
        break;
      }
      for (auto& idx : SplitTopView(remaining, k))
        if (static_cast<int>(idx.size()) >= kMinPartPoints && !expired()) candidate(std::move(idx));
    }
    // The candidate that explains the most of the remaining points with a verified pose.
    int best = -1;
    double best_key = 0;
    auto choose = [&](size_t from) {
      for (size_t c = from; c < candidates.size(); ++c) {
        if (!candidates[c].found) continue;
        const double explained = static_cast<double>(remaining.size()) -
                                 static_cast<double>(unexplained(candidates[c]).size());
        const double key = explained * candidates[c].score;
        if (key > best_key) best_key = key, best = static_cast<int>(c);
      }
    };
    choose(0);
    // None: the segmentation's surfaces, one by one and in adjacent pairs, as products (a k-means
    // part cuts across products, and one that holds a neighbour's pixels fails `missed`).
    if (best < 0) {
      const size_t from = candidates.size();
      for (auto& idx : SurfaceParts(remaining, obs, kMinPartPoints)) {
        if (static_cast<int>(idx.size()) == remaining.size()) continue;
        if (expired()) {
          cut = true;
          break;
        }
        candidate(std::move(idx));
      }
      choose(from);
    }
    // None still, and none found before (the pieces below get a wider search): the
    // well-explained candidates without the fringe their parts hold.
    if (best < 0 && found.empty()) {
      const size_t from = candidates.size();
      for (size_t c = 0; c < from && !expired(); ++c) {
        if (!trimmable(candidates[c])) continue;
        const perception::Cloud part = candidate_points[c].empty()
                                           ? remaining
                                           : perception::Subset(remaining, candidate_points[c]);
        std::vector<int> idx;  // into `remaining`
        for (const int i : covered(part, candidates[c]))
          idx.push_back(candidate_points[c].empty() ? i
                                                    : candidate_points[c][static_cast<size_t>(i)]);
        if (static_cast<int>(idx.size()) >= kMinPartPoints &&
            idx.size() < static_cast<size_t>(part.size()))
          candidate(std::move(idx));
      }
      choose(from);
    }
    if (best < 0) break;
    PriorRegistration chosen = candidates[static_cast<size_t>(best)];
    const std::vector<int>& idx = candidate_points[static_cast<size_t>(best)];
    if (p.image_refine_candidates > 0) {
      const PriorRegistration again =
          reg(idx.empty() ? remaining : perception::Subset(remaining, idx), split);
      if (again.found) chosen = again;
    }
    const std::vector<int> rest = unexplained(chosen);
    found.push_back(std::move(chosen));
    remaining = perception::Subset(remaining, rest);
    open_window();
  }
  if (found.empty()) {
    if (!cut && !expired()) fallback(cluster, whole);
    whole.budget_cut = whole.budget_cut || cut;
    return shared({whole});
  }
  // What is left: the fringes of the products found and any product the split did not find (a
  // small one beside large ones, or one whose resting pose the candidates' narrower search does
  // not try). Each connected piece of it big enough to be a product gets the full search, and is
  // kept when its likelihood is at least kMinPieceScore (pieces of a product no model knows were
  // fitted by small models at -0.13 to 0.09 in LocalizeCli's broken-model test; a right pose of
  // a piece, a bracket-l on touching seed 76 (tuned on), scored 0.299, and 0.3 lost it). When
  // the points no piece explains are a tenth of the cluster or more (less is fringe), they are
  // reported as a product no model explains.
  //
  // A piece whose best pose fails the thresholds yet explains the depth well (likelihood at least
  // kSplitPieceScore; pieces of an unknown product score under 0.1, as above) holds more than one
  // product: a second product touching it (two blob-b side by side, which one pose straddles) or
  // a neighbour's fringe. Its parts are tried as products (the points its best pose explains,
  // those its render covers, and its top-view k-means parts, k = 2, 3); the one that explains
  // most (as above) is kept and the piece's other points go on as a piece.
  constexpr double kSplitPieceScore = 0.3;
  auto piece_parts = [&](const perception::Cloud& c, const PriorRegistration& r) {
    std::vector<std::vector<int>> parts;
    const std::vector<int> out = unexplained_of(r, c, 1.5 * p.inlier_distance);
    if (!out.empty()) parts.push_back(Complement(c.size(), out));
    parts.push_back(covered(c, r));
    for (int k = 2; k <= 3 && c.size() >= 2 * k * kMinPartPoints; ++k)
      for (auto& idx : SplitTopView(c, k)) parts.push_back(std::move(idx));
    std::erase_if(parts, [&](const auto& idx) {
      return static_cast<int>(idx.size()) < kMinPartPoints ||
             static_cast<int>(idx.size()) == c.size();
    });
    return parts;
  };
  std::vector<int> left;  // indices into `remaining` that no piece's model explains
  PriorRegistration why;  // the largest unexplained piece's result
  std::vector<std::vector<int>> pieces = ConnectedPieces(remaining, obs, 2 * p.inlier_distance);
  for (size_t next = 0; next < pieces.size(); ++next) {
    const std::vector<int> piece = pieces[next];  // a copy: `pieces` may grow below
    if (static_cast<int>(piece.size()) >= kMinPartPoints && !cut && !expired()) {
      const perception::Cloud piece_points = perception::Subset(remaining, piece);
      PriorRegistration r = reg(piece_points, split);
      if (r.found && r.score >= kMinPieceScore) {
        found.push_back(std::move(r));
        continue;
      }
      if (!r.found && r.model >= 0 && r.score >= kSplitPieceScore) {
        std::optional<PriorRegistration> best;
        std::vector<int> best_out;  // the piece's points it does not explain (into piece_points)
        double best_key = 0;
        for (const std::vector<int>& part : piece_parts(piece_points, r)) {
          if (expired()) break;
          PriorRegistration q = reg(perception::Subset(piece_points, part), split);
          if (!q.found || q.score < kMinPieceScore) continue;
          std::vector<int> out = unexplained_of(q, piece_points, 1.5 * p.inlier_distance);
          const double key = static_cast<double>(piece_points.size() - out.size()) * q.score;
          if (key > best_key) best_key = key, best = std::move(q), best_out = std::move(out);
        }
        if (best) {
          std::vector<int> rest;  // indices into `remaining`
          for (const int i : best_out) rest.push_back(piece[static_cast<size_t>(i)]);
          found.push_back(std::move(*best));
          if (!rest.empty()) pieces.push_back(std::move(rest));
          continue;
        }
      }
      if (r.found) {
        r.found = false;
        r.reason = "its best pose explains the depth too little (likelihood " +
                   std::to_string(r.score) + ")";
      }
      if (why.reason.empty()) why = std::move(r);
    }
    left.insert(left.end(), piece.begin(), piece.end());
  }
  if (static_cast<int>(left.size()) >= kMinPartPoints &&
      static_cast<int>(left.size()) > static_cast<int>(0.1 * cluster.size())) {
    std::sort(left.begin(), left.end());
    PriorRegistration rest = why;
    if (rest.reason.empty())
      rest.reason = "in pieces of under " + std::to_string(kMinPartPoints) + " points";
    if (cut || expired()) {
      rest.budget_cut = true;
      rest.reason = "the time budget ran out";
    } else {
      fallback(perception::Subset(remaining, left), rest);
    }
    if (!rest.found)
      rest.reason = std::to_string(left.size()) + " of the cluster's points left unexplained (" +
                    rest.reason + ")";
    found.push_back(std::move(rest));
  }
  return shared(std::move(found));
}

}  // namespace stablegrasp::registration
