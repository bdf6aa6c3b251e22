#include "registration/prior_registration.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>

#include "core/error.h"

namespace stablegrasp::registration {
namespace {

struct Hypothesis {
  int rest{0};
  double yaw_deg{0};
  core::Pose X_CO{core::Pose::Identity()};
  double score{0};
};

/// Sum over points of max(0, 1 - d^2 / tau^2) with d the distance to the posed model.
double Score(const core::Points3& pts_C, const LibraryModel& m, const core::Pose& X_CO,
             double tau) {
  const core::Pose X_OC = X_CO.inverse();
  double s = 0, d2 = 0;
  for (Eigen::Index i = 0; i < pts_C.cols(); ++i)
    if (m.grid.Nearest(X_OC * pts_C.col(i), tau, &d2) >= 0) s += 1 - d2 / (tau * tau);
  return s / static_cast<double>(pts_C.cols());
}

/// Point-to-plane ICP (model normals) with small-angle steps about the cluster's centroid. With
/// `planar` only x, y and the yaw move (the part keeps its resting pose on the belt); otherwise all
/// six. Steps are damped, so a symmetry's free rotation (a round cap's yaw) stays put instead of
/// making the normal equations singular.
core::Pose Icp(const core::Points3& pts_C, const LibraryModel& m, core::Pose X_CO, double tau,
               int iterations, bool planar) {
  const Eigen::Vector3d c = pts_C.rowwise().mean();
  for (int it = 0; it < iterations; ++it) {
    const core::Pose X_OC = X_CO.inverse();
    Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
    int used = 0;
    for (Eigen::Index i = 0; i < pts_C.cols(); ++i) {
      double d2 = 0;
      const int j = m.grid.Nearest(X_OC * pts_C.col(i), tau, &d2);
      if (j < 0) continue;
      const Eigen::Vector3d q = X_CO * m.samples.positions.col(j) - c;  // model point, cell
      const Eigen::Vector3d n = X_CO.linear() * m.samples.normals.col(j);
      // Minimise sum (n . (p - (dR q + dt)))^2 over the small motion (w, dt) of the model.
      Eigen::Matrix<double, 6, 1> J;
      J << q.cross(n), n;
      if (planar) J(0) = J(1) = J(5) = 0;
      const double r = n.dot(pts_C.col(i) - c - q);
      A += J * J.transpose();
      b += J * r;
      ++used;
    }
    if (used < 6) break;
    // Levenberg damping relative to the problem's scale; frozen coordinates get a pure ridge.
    const double lambda = 1e-6 * A.trace() / 6 + 1e-12;
    A.diagonal().array() += lambda;
    const Eigen::Matrix<double, 6, 1> x = A.ldlt().solve(b);
    if (!x.allFinite()) break;
    core::Pose dX = core::Pose::Identity();
    const double angle = x.head<3>().norm();
    if (angle > 0) dX.linear() = Eigen::AngleAxisd(angle, x.head<3>() / angle).toRotationMatrix();
    dX.translation() = c - dX.linear() * c + x.tail<3>();
    X_CO = dX * X_CO;
    if (x.head<3>().norm() < 1e-6 && x.tail<3>().norm() < 1e-7) break;
  }
  return X_CO;
}

}  // namespace

std::vector<int> ClusterPixels(const perception::Cloud& cluster, const Observation& obs) {
  std::vector<int> out;
  if (static_cast<int>(cluster.pixels.size()) == cluster.size()) {
    out = cluster.pixels;  // the pixels the points came from
  } else {  // a cloud without pixels: project (pixel centres at integer coordinates)
    const core::Pose X_KC = obs.X_CK.inverse();
    out.reserve(static_cast<size_t>(cluster.size()));
    for (int i = 0; i < cluster.size(); ++i) {
      const Eigen::Vector3d p_K = X_KC * cluster.points.col(i);
      if (p_K.z() <= 0) continue;
      const Eigen::Vector2d uv = obs.camera.Project(p_K);
      const int x = static_cast<int>(std::lround(uv.x())), y = static_cast<int>(std::lround(uv.y()));
      if (x >= 0 && y >= 0 && x < obs.camera.width && y < obs.camera.height)
        out.push_back(y * obs.camera.width + x);
    }
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

Verification VerifyByRendering(const LibraryModel& m, const core::Pose& X_CO,
                               const Observation& obs, const std::vector<int>& cluster_pixels,
                               double tol, double agreement_width) {
  Verification v;
  // The render covers the whole posed model: a model larger than the product it is placed on is
  // contradicted where the belt is seen around that product.
  const core::Pose pose_OK = X_CO.inverse() * obs.X_CK;  // X_OK: a macro of <unistd.h>
  const datasets::PixelBox box =
      datasets::ProjectedBox(obs.camera, pose_OK, m.samples.positions, 3, 4);
  const int box_w = box.x1 - box.x0;
  std::vector<uint8_t> covered(static_cast<size_t>(std::max(0, box_w * (box.y1 - box.y0))), 0);
  std::vector<float> rendered_depth(covered.size(), 0.0f);
  // Rays in the model's frame: the model's Embree scene is built once, at identity.
  datasets::CastPixelBox(*m.caster, obs.camera, pose_OK, box,
                         [&](int x, int y, const datasets::RayHit& h) {
                           const size_t k = static_cast<size_t>((y - box.y0) * box_w + x - box.x0);
                           covered[k] = 1;
                           rendered_depth[k] = static_cast<float>(h.distance);
                         });
  // Agreement over the silhouette's interior: a rim pixel mixes the part and what lies behind it
  // in any depth sensor (and a thin part is mostly rim), so it neither explains nor contradicts.
  int agree = 0, through = 0;
  double agreement = 0;
  const int box_h = box.y1 - box.y0;
  for (int by = 0; by < box_h; ++by)
    for (int bx = 0; bx < box_w; ++bx) {
      const size_t k = static_cast<size_t>(by * box_w + bx);
      if (!covered[k]) continue;
      const bool rim = bx == 0 || by == 0 || bx == box_w - 1 || by == box_h - 1 ||
                       !covered[k - 1] || !covered[k + 1] ||
                       !covered[k - static_cast<size_t>(box_w)] ||
                       !covered[k + static_cast<size_t>(box_w)];
      if (rim) continue;
      ++v.rendered;
      const double z_obs = obs.depth->at(box.x0 + bx, box.y0 + by);
      if (z_obs <= 0) continue;  // no return: neither
      const double residual = z_obs - rendered_depth[k];
      if (std::abs(residual) <= tol) {
        ++agree;
        const double a = residual / agreement_width;
        agreement += std::max(0.0, 1 - a * a);
      } else if (residual > tol) {
        ++through;
      }
    }
  if (v.rendered > 0) {
    v.explained = static_cast<double>(agree) / v.rendered;
    v.agreement = agreement / v.rendered;
    v.contradicted = static_cast<double>(through) / v.rendered;
  }
  int missed = 0;
  for (const int pixel : cluster_pixels) {
    const int x = pixel % obs.camera.width, y = pixel / obs.camera.width;
    const bool inside = x >= box.x0 && x < box.x1 && y >= box.y0 && y < box.y1;
    missed += inside && covered[static_cast<size_t>((y - box.y0) * box_w + x - box.x0)] ? 0 : 1;
  }
  if (!cluster_pixels.empty())
    v.missed = static_cast<double>(missed) / static_cast<double>(cluster_pixels.size());
  return v;
}

PriorRegistration RegisterWithRestingPrior(const perception::Cloud& cluster,
                                           const ModelLibrary& library, const Observation& obs,
                                           const PriorRegistrationParams& p) {
  core::ThrowInputErrorUnless(p.yaw_step_deg > 0 && p.score_points > 0 && p.icp_points > 0 &&
                                  p.inlier_distance > 0 && p.refine_candidates > 0,
                              "registration needs a positive yaw step, point counts, inlier "
                              "distance and candidate count");
  PriorRegistration out;
  if (cluster.size() < 10) {
    out.reason = "cluster too small to register";
    return out;
  }
  // Coarse-score subsample.
  const int stride = std::max(1, cluster.size() / p.score_points);
  core::Points3 sample(3, (cluster.size() + stride - 1) / stride);
  for (int i = 0, j = 0; i < cluster.size(); i += stride) sample.col(j++) = cluster.points.col(i);
  const Eigen::Vector2d centroid = cluster.points.topRows<2>().rowwise().mean();
  std::vector<double> heights(static_cast<size_t>(cluster.size()));
  for (int i = 0; i < cluster.size(); ++i) heights[static_cast<size_t>(i)] = cluster.points(2, i);
  std::nth_element(heights.begin(),
                   heights.begin() + static_cast<long>(0.98 * (heights.size() - 1)), heights.end());
  const double cluster_top =
      heights[static_cast<size_t>(0.98 * (heights.size() - 1))];  // robust to outliers

  const std::vector<int> pixels = ClusterPixels(cluster, obs);
  // ICP of every hypothesis on at most icp_points points; the chosen pose is polished on all.
  const int icp_stride = std::max(1, cluster.size() / std::max(1, p.icp_points));
  core::Points3 icp_points(3, (cluster.size() + icp_stride - 1) / icp_stride);
  for (int i = 0, j = 0; i < cluster.size(); i += icp_stride)
    icp_points.col(j++) = cluster.points.col(i);
  // Fitness and RMSE over the whole cluster, verification by rendering, and the score.
  auto evaluate = [&](int mi, const core::Pose& X) {
    const LibraryModel& m = library.model(mi);
    PriorRegistration e;
    e.model = mi;
    e.X_CO = X;
    const core::Pose X_OC = X.inverse();
    int inliers = 0;
    double sse = 0, d2 = 0;
    for (int i = 0; i < cluster.size(); ++i)
      if (m.grid.Nearest(X_OC * cluster.points.col(i), p.inlier_distance, &d2) >= 0)
        ++inliers, sse += d2;
    e.fitness = static_cast<double>(inliers) / cluster.size();
    e.rmse = inliers > 0 ? std::sqrt(sse / inliers) : 1.0;
    const Verification ver = VerifyByRendering(m, X, obs, pixels);
    e.explained = ver.explained, e.contradicted = ver.contradicted, e.missed = ver.missed;
    e.score = e.fitness * ver.agreement * (1 - ver.contradicted) * (1 - ver.missed);
    return e;
  };
  std::vector<double> best_score(static_cast<size_t>(library.size()), 0.0);
  double best = -std::numeric_limits<double>::infinity();
  std::vector<std::vector<Hypothesis>> model_hyps(static_cast<size_t>(library.size()));
  double best_coarse = 0;
  for (int mi = 0; mi < library.size(); ++mi) {
    const LibraryModel& m = library.model(mi);
    std::vector<Hypothesis> hyps;
    const int rests = std::min<int>(p.max_resting_poses, static_cast<int>(m.resting_poses.size()));
    for (int r = 0; r < rests; ++r) {
      const datasets::RestingPose& rest = m.resting_poses[static_cast<size_t>(r)];
      // Height prior: the part's top in this resting pose must match the cluster's top.
      const double top = (rest.R_CO * m.samples.positions).row(2).maxCoeff() + rest.height;
      if (std::abs(top - cluster_top) > p.max_height_difference) continue;
      // Centroid (xy) of the model's upward-facing samples at yaw 0; a yaw only turns it, since
      // turning about z changes no normal's z.
      const core::Pose X0 = datasets::PlaceOnPlane(rest, 0, 0, 0);
      Eigen::Vector2d visible0 = Eigen::Vector2d::Zero();
      int count = 0;
      for (Eigen::Index i = 0; i < m.samples.positions.cols(); i += 3)
        if ((X0.linear() * m.samples.normals.col(i)).z() > 0.3)
          visible0 += (X0 * m.samples.positions.col(i)).head<2>(), ++count;
      if (count == 0) continue;
      visible0 /= count;
      for (double yaw = 0; yaw < 360; yaw += p.yaw_step_deg) {
        const double a = yaw * std::numbers::pi / 180;
        core::Pose X = datasets::PlaceOnPlane(rest, 0, 0, a);
        // Put that centroid over the cluster's centroid.
        X.translation().head<2>() += centroid - Eigen::Rotation2Dd(a) * visible0;
        hyps.push_back({r, yaw, X, Score(sample, m, X, p.inlier_distance)});
      }
    }
    // Diversity: the best yaw of each resting pose first, then the next best yaws at least
    // min_yaw_separation from those kept of the same resting pose (a lying cap seen end to end
    // scores nearly alike both ways round); a shape's own near-symmetries otherwise fill the
    // candidates with one resting pose and one yaw.
    std::sort(hyps.begin(), hyps.end(),
              [](const auto& a, const auto& b) { return a.score > b.score; });
    std::vector<Hypothesis> kept;
    for (const auto& h : hyps)
      if (std::none_of(kept.begin(), kept.end(),
                       [&](const Hypothesis& q) { return q.rest == h.rest; }))
        kept.push_back(h);
    for (const auto& h : hyps) {
      if (static_cast<int>(kept.size()) >= p.refine_candidates) break;
      if (std::none_of(kept.begin(), kept.end(), [&](const Hypothesis& q) {
            const double d = std::abs(std::remainder(q.yaw_deg - h.yaw_deg, 360.0));
            return q.rest == h.rest && d < p.min_yaw_separation_deg;
          }))
        kept.push_back(h);
    }
    hyps = std::move(kept);
    // The centroid placement is off along the axis of a lying part seen obliquely: search a small
    // grid of shifts for each kept hypothesis before ICP.
    const int keep = std::min<int>(p.refine_candidates, static_cast<int>(hyps.size()));
    for (int h = 0; h < keep; ++h) {
      Hypothesis& hyp = hyps[static_cast<size_t>(h)];
      // The yaw to within a quarter of the grid step (turning about the cluster's centroid).
      for (double dyaw = p.yaw_step_deg / 2; dyaw >= p.yaw_step_deg / 4; dyaw /= 2) {
        const core::Pose start = hyp.X_CO;
        const double start_yaw = hyp.yaw_deg;
        for (const double sign : {-1.0, 1.0}) {
          core::Pose turn = core::Pose::Identity();
          turn.linear() = Eigen::AngleAxisd(sign * dyaw * std::numbers::pi / 180,
                                            Eigen::Vector3d::UnitZ())
                              .toRotationMatrix();
          const Eigen::Vector3d c(centroid.x(), centroid.y(), 0);
          turn.translation() = c - turn.linear() * c;
          const core::Pose X = turn * start;
          const double score = Score(sample, m, X, p.inlier_distance);
          if (score > hyp.score) hyp.score = score, hyp.X_CO = X, hyp.yaw_deg = start_yaw + sign * dyaw;
        }
      }
      // Coarse to fine: a 3 x 3 grid at shift_step x 2^(shift_levels-1), then halving the step
      // around the best so far.
      for (int level = p.shift_levels - 1; level >= 0; --level) {
        const core::Pose start = hyp.X_CO;
        const double step = p.shift_step * (1 << level);
        for (int ix = -1; ix <= 1; ++ix)
          for (int iy = -1; iy <= 1; ++iy) {
            if (ix == 0 && iy == 0) continue;
            core::Pose X = start;
            X.translation() += Eigen::Vector3d(ix * step, iy * step, 0);
            const double score = Score(sample, m, X, p.inlier_distance);
            if (score > hyp.score) hyp.score = score, hyp.X_CO = X;
          }
      }
    }
    hyps.resize(static_cast<size_t>(keep));
    for (const Hypothesis& h : hyps) best_coarse = std::max(best_coarse, h.score);
    model_hyps[static_cast<size_t>(mi)] = std::move(hyps);
  }
  // Only hypotheses that score near the best of all models before ICP are refined.
  for (int mi = 0; mi < library.size(); ++mi) {
    const LibraryModel& m = library.model(mi);
    const std::vector<Hypothesis>& hyps = model_hyps[static_cast<size_t>(mi)];
    for (size_t h = 0; h < hyps.size(); ++h) {
      if (hyps[h].score < p.refine_score_ratio * best_coarse) continue;
      const core::Pose X =
          Icp(icp_points, m, hyps[h].X_CO, p.inlier_distance, p.icp_iterations, p.planar_icp);
      const PriorRegistration e = evaluate(mi, X);
      const double score = e.score;
      best_score[static_cast<size_t>(mi)] = std::max(best_score[static_cast<size_t>(mi)], score);
      // The resting pose's probability breaks near-ties: views that fit about equally well are
      // told apart by how often the part lies that way.
      const double key =
          score + p.rest_prior_weight *
                      std::log(std::max(1e-4, m.resting_poses[static_cast<size_t>(hyps[h].rest)].probability));
      if (key > best) {
        best = key;
        out = e;
        out.resting_pose = hyps[h].rest;
      }
    }
  }
  if (out.model >= 0 && icp_stride > 1) {  // polish on every point
    const int rest = out.resting_pose;
    out = evaluate(out.model, Icp(cluster.points, library.model(out.model), out.X_CO,
                                  p.inlier_distance, p.icp_iterations, p.planar_icp));
    out.resting_pose = rest;
  }
  for (int mi = 0; mi < library.size(); ++mi)
    if (mi != out.model)
      out.runner_up_score = std::max(out.runner_up_score, best_score[static_cast<size_t>(mi)]);
  out.found = out.model >= 0 && out.fitness >= p.min_fitness && out.explained >= p.min_explained &&
              out.contradicted <= p.max_contradicted && out.missed <= p.max_missed &&
              out.rmse <= p.max_rmse;
  if (!out.found)
    out.reason = "no model fits: best inlier share " + std::to_string(out.fitness) +
                 ", render explains " + std::to_string(out.explained) + " and contradicts " +
                 std::to_string(out.contradicted) + ", misses " +
                 std::to_string(out.missed) + " of the cluster, RMSE " + std::to_string(1e3 * out.rmse) +
                 " mm";
  return out;
}

namespace {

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

}  // namespace

std::vector<PriorRegistration> RegisterTouching(const perception::Cloud& cluster,
                                                const ModelLibrary& library, const Observation& obs,
                                                const PriorRegistrationParams& p, int max_parts) {
  PriorRegistration whole = RegisterWithRestingPrior(cluster, library, obs, p);
  if (whole.found) return {whole};
  // Several products: register the best one, remove the points it explains, go on with the rest.
  // A model placed at the centroid of two products fits neither, so the candidates for the next
  // product come from the remaining points and from their top-view k-means parts.
  constexpr int kMinPartPoints = 30;
  std::vector<PriorRegistration> found;
  perception::Cloud remaining = cluster;
  // The registration of `remaining` as a whole, while it is current (the leftover report reuses
  // it when no candidate explains more).
  std::optional<PriorRegistration> remaining_whole;
  while (static_cast<int>(found.size()) < max_parts && remaining.size() >= kMinPartPoints) {
    std::vector<PriorRegistration> candidates;
    if (!found.empty()) {
      remaining_whole = RegisterWithRestingPrior(remaining, library, obs, p);
      candidates.push_back(*remaining_whole);
    }
    for (int k = 2; k <= max_parts; ++k) {
      if (remaining.size() < 2 * k * kMinPartPoints) break;
      for (const auto& idx : SplitTopView(remaining, k))
        if (static_cast<int>(idx.size()) >= kMinPartPoints)
          candidates.push_back(
              RegisterWithRestingPrior(perception::Subset(remaining, idx), library, obs, p));
    }
    // The candidate that explains the most of the remaining points with a verified pose.
    int best = -1;
    std::vector<int> best_rest;
    double best_key = 0;
    for (size_t c = 0; c < candidates.size(); ++c) {
      if (!candidates[c].found) continue;
      const LibraryModel& m = library.model(candidates[c].model);
      const core::Pose X_OC = candidates[c].X_CO.inverse();
      std::vector<int> rest;
      double d2 = 0;
      for (int i = 0; i < remaining.size(); ++i)
        if (m.grid.Nearest(X_OC * remaining.points.col(i), 1.5 * p.inlier_distance, &d2) < 0)
          rest.push_back(i);
      const double explained =
          static_cast<double>(remaining.size()) - static_cast<double>(rest.size());
      const double key = explained * candidates[c].score;
      if (key > best_key) best_key = key, best = static_cast<int>(c), best_rest = std::move(rest);
    }
    if (best < 0) break;
    found.push_back(candidates[static_cast<size_t>(best)]);
    remaining = perception::Subset(remaining, best_rest);
    remaining_whole.reset();
  }
  if (found.empty()) return {whole};
  if (remaining.size() >= kMinPartPoints &&
      remaining.size() > static_cast<int>(0.1 * cluster.size())) {
    PriorRegistration rest =
        remaining_whole ? *remaining_whole : RegisterWithRestingPrior(remaining, library, obs, p);
    if (!rest.found)
      rest.reason = std::to_string(remaining.size()) + " of the cluster's points left unexplained (" +
                    rest.reason + ")";
    found.push_back(rest);
  }
  return found;
}

}  // namespace stablegrasp::registration
