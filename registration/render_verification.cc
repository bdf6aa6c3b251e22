#include "registration/render_verification.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>

#include "core/work_clock.h"
#include "geometry/raycaster.h"
#include "registration/work_costs.h"

namespace stablegrasp::registration {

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

namespace {

/// Pixels of the render box compared one by one; a larger box is compared on a coarser grid.
constexpr double kFullBoxPixels = 20000;

/// (3 sigma)^2: the cost of a pixel the prediction cannot explain.
constexpr double kCap = 9;

/// The posed model rendered on every s-th pixel of its box in x and y (the grid, w x h), the
/// depth predicted there and which grid pixels are the cluster's.
struct RenderedBox {
  geometry::PixelBox box;
  int s{1};
  int w{0}, h{0};
  std::vector<uint8_t> covered, in_cluster;
  /// Predicted depth: the model where it is seen, else the belt (z = 0 in the cell).
  std::vector<float> predicted, belt;
  size_t At(int bx, int by) const { return static_cast<size_t>(by * w + bx); }
};

RenderedBox RenderBox(const LibraryModel& m, const core::Pose& X_CO, const Observation& obs) {
  RenderedBox r;
  // The render covers the whole posed model (and a margin of belt around it): a model larger than
  // the product it is placed on is contradicted where the belt is seen around that product.
  const core::Pose pose_OK = X_CO.inverse() * obs.X_CK;  // X_OK: a macro of <unistd.h>
  r.box = geometry::ProjectedBox(obs.camera, pose_OK, m.samples.positions, 3, 4);
  const geometry::PixelBox& box = r.box;
  // A large part seen close (a 200 mm box at 1,000 px focal length covers 10^5 pixels) is
  // compared on every s-th pixel in x and y: s = 1 up to kFullBoxPixels pixels, so that one
  // comparison stays cheap. With s > 1 the lateral jitter is left out (it acts on one
  // pixel's rim, which the coarse grid does not resolve).
  const int full_w = box.x1 - box.x0, full_h = box.y1 - box.y0;
  const int s = std::max(
      1, static_cast<int>(std::ceil(
             std::sqrt(std::max(0.0, static_cast<double>(full_w) * full_h) / kFullBoxPixels))));
  const int box_w = (full_w + s - 1) / s, box_h = (full_h + s - 1) / s;
  r.s = s, r.w = box_w, r.h = box_h;
  const size_t area = static_cast<size_t>(std::max(0, box_w * box_h));
  core::WorkClock::Charge(kRenderPixelUs * static_cast<double>(area));
  r.covered.assign(area, 0), r.in_cluster.assign(area, 0);
  r.predicted.assign(area, 0.0f), r.belt.assign(area, 0.0f);
  geometry::CastPixelBox(
      *m.caster, obs.camera, pose_OK, box,
      [&](int x, int y, const geometry::RayHit& h) {
        const size_t k = static_cast<size_t>((y - box.y0) / s * box_w + (x - box.x0) / s);
        r.covered[k] = 1;
        r.predicted[k] = static_cast<float>(h.distance);
      },
      s);
  const Eigen::Matrix3d R_CK = obs.X_CK.linear();
  const double camera_height = obs.X_CK.translation().z();
  for (int by = 0; by < box_h; ++by)
    for (int bx = 0; bx < box_w; ++bx) {
      const size_t k = static_cast<size_t>(by * box_w + bx);
      const double down =
          (R_CK * obs.camera.Ray(Eigen::Vector2d(box.x0 + s * bx, box.y0 + s * by))).z();
      r.belt[k] = down < -1e-9 ? static_cast<float>(camera_height / -down) : 1e3f;
      if (!r.covered[k]) r.predicted[k] = r.belt[k];
    }
  return r;
}

/// Marks the cluster's pixels on the grid and names those the render does not cover
/// (v.missed_pixels); returns the cluster pixels the grid stands for (outside the box: 1 / s^2
/// each).
double MarkCluster(RenderedBox& r, const Observation& obs, const std::vector<int>& cluster_pixels,
                   Verification& v) {
  const geometry::PixelBox& box = r.box;
  const int s = r.s;
  double on_grid = 0;
  for (const int pixel : cluster_pixels) {
    const int x = pixel % obs.camera.width, y = pixel / obs.camera.width;
    const bool inside = x >= box.x0 && x < box.x1 && y >= box.y0 && y < box.y1;
    const size_t k = static_cast<size_t>((y - box.y0) / s * r.w + (x - box.x0) / s);
    const bool grid = (x - box.x0) % s == 0 && (y - box.y0) % s == 0;
    if (inside && grid) r.in_cluster[k] = 1;
    on_grid += inside ? (grid ? 1.0 : 0.0) : 1.0 / (s * s);
    if (!(inside && r.covered[k])) v.missed_pixels.push_back(pixel);
  }
  return on_grid;
}

double Cost(double z_obs, double z_pred, double sigma) {
  const double q = (z_obs - z_pred) / sigma;
  return std::min(q * q, kCap);
}

/// Adds to `gain` the likelihood's saving against the bare belt at grid pixel (bx, by), off the
/// border with a return z_obs, when the model touches its neighbourhood. `w`: the lateral
/// jitter's weights (a pixel's sample comes from itself or a 4- or 8-neighbour).
void AddPixelGain(const RenderedBox& r, int bx, int by, double z_obs, double fx,
                  const perception::SensorProfile& sensor, const double (&w)[3], double& gain) {
  const size_t k = r.At(bx, by);
  bool near_model = false;
  float lo = r.predicted[k], hi = r.predicted[k];
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      const size_t j = static_cast<size_t>((by + dy) * r.w + bx + dx);
      near_model |= r.covered[j] != 0;
      lo = std::min(lo, r.predicted[j]), hi = std::max(hi, r.predicted[j]);
    }
  if (!near_model) return;
  const double sigma = sensor.Sigma(r.predicted[k], fx);
  // Seen nearer than every prediction and not the cluster's: something else occludes it.
  const bool occluded = !r.in_cluster[k] && z_obs < lo - 3 * sigma;
  double cost_model = 0;
  if (occluded) {
  } else if (r.s > 1 || hi - lo < 0.5 * sigma) {  // flat: the jitter changes nothing
    cost_model = Cost(z_obs, r.predicted[k], sigma);
  } else {
    double p = 0;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const double q =
            (z_obs - r.predicted[static_cast<size_t>((by + dy) * r.w + bx + dx)]) / sigma;
        p += w[dy + 1] * w[dx + 1] * std::exp(-0.5 * q * q);
      }
    cost_model = std::min(-2 * std::log(std::max(p, 1e-300)), kCap);
  }
  const bool belt_occluded = !r.in_cluster[k] && z_obs < r.belt[k] - 3 * sigma;
  gain += (belt_occluded ? 0 : Cost(z_obs, r.belt[k], sigma)) - cost_model;
}

/// Likelihood against the bare belt, summed over pixels whose neighbourhood the model touches.
double LikelihoodGain(const RenderedBox& r, const Observation& obs,
                      const perception::SensorProfile& sensor) {
  // Lateral jitter: a pixel's sample comes from itself or a 4- or 8-neighbour with these weights.
  const double w0 = sensor.LateralCentreWeight(), w1 = (1 - w0) / 2;
  const double w[3] = {w1, w0, w1};
  double gain = 0;
  for (int by = 0; by < r.h; ++by)
    for (int bx = 0; bx < r.w; ++bx) {
      const bool border = bx == 0 || by == 0 || bx == r.w - 1 || by == r.h - 1;
      const double z_obs = obs.depth->at(r.box.x0 + r.s * bx, r.box.y0 + r.s * by);
      if (!border && z_obs > 0) AddPixelGain(r, bx, by, z_obs, obs.camera.fx, sensor, w, gain);
    }
  return gain;
}

/// Explained and contradicted over the silhouette's interior (a thin part is mostly rim): the
/// interior pixels that agree (first) and that the camera sees through (second); the others are
/// counted in v.
std::pair<int, int> CountInterior(const RenderedBox& r, const Observation& obs, double tol,
                                  Verification& v) {
  int agree = 0, through = 0;
  for (int by = 0; by < r.h; ++by)
    for (int bx = 0; bx < r.w; ++bx) {
      const size_t k = r.At(bx, by);
      const bool border = bx == 0 || by == 0 || bx == r.w - 1 || by == r.h - 1;
      const double z_obs = obs.depth->at(r.box.x0 + r.s * bx, r.box.y0 + r.s * by);
      if (!r.covered[k] || border || !r.covered[k - 1] || !r.covered[k + 1] ||
          !r.covered[k - static_cast<size_t>(r.w)] || !r.covered[k + static_cast<size_t>(r.w)])
        continue;
      if (z_obs <= 0) {  // no return (a dark or shiny surface, a shadow): says nothing
        ++v.no_return;
        continue;
      }
      const double residual = z_obs - r.predicted[k];
      // Seen nearer and not the cluster's: something in front hides the model here (a neighbour,
      // the edge of the plane it stands behind); such a pixel says nothing about the pose.
      if (residual < -tol && !r.in_cluster[k]) {
        ++v.occluded;
        continue;
      }
      ++v.rendered;
      if (std::abs(residual) <= tol)
        ++agree;
      else if (residual > tol)
        ++through;
    }
  return {agree, through};
}

}  // namespace

Verification VerifyByRendering(const LibraryModel& m, const core::Pose& X_CO,
                               const Observation& obs, const std::vector<int>& cluster_pixels,
                               double tol, const perception::SensorProfile& sensor) {
  Verification v;
  RenderedBox r = RenderBox(m, X_CO, obs);
  const double on_grid = MarkCluster(r, obs, cluster_pixels, v);
  const int missed = static_cast<int>(v.missed_pixels.size());
  const double gain = LikelihoodGain(r, obs, sensor);
  const auto [agree, through] = CountInterior(r, obs, tol, v);
  if (v.rendered > 0) {
    v.explained = static_cast<double>(agree) / v.rendered;
    v.contradicted = static_cast<double>(through) / v.rendered;
  }
  if (!cluster_pixels.empty()) {
    const double n = static_cast<double>(cluster_pixels.size());
    v.missed = missed / n;
    // Per cluster pixel on the grid compared (all of them when s = 1).
    v.likelihood = gain / (kCap * (r.s == 1 ? n : std::max(1.0, on_grid)));
  }
  return v;
}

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
  core::WorkClock::Charge(kScorePointUs * static_cast<double>(cluster.size()));
  e.fitness = static_cast<double>(inliers) / cluster.size();
  e.rmse = inliers > 0 ? std::sqrt(sse / inliers) : 1.0;
  const Verification ver = VerifyByRendering(m, X, obs, pixels, p.depth_tolerance, p.sensor);
  e.explained = ver.explained, e.contradicted = ver.contradicted, e.missed = ver.missed;
  if (ver.rendered + ver.occluded > 0)
    e.seen = static_cast<double>(ver.rendered) / (ver.rendered + ver.occluded);
  e.score = ver.likelihood;
  return e;
}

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

}  // namespace stablegrasp::registration
