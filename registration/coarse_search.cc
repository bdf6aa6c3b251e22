#include "registration/coarse_search.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>

#include "core/process.h"
#include "core/work_clock.h"
#include "registration/work_costs.h"

namespace stablegrasp::registration {

double Score(const core::Points3& pts_C, const LibraryModel& m, const core::Pose& X_CO, double tau,
             double abandon) {
  const core::Pose X_OC = X_CO.inverse();
  double s = 0, d2 = 0;
  const Eigen::Index n = pts_C.cols();
  for (Eigen::Index start = 0; start < 3; ++start) {
    for (Eigen::Index i = start; i < n; i += 3)
      if (m.grid.Nearest(X_OC * pts_C.col(i), tau, &d2) >= 0) s += 1 - d2 / (tau * tau);
    core::WorkClock::Charge(kScorePointUs * static_cast<double>((n - start + 2) / 3));
    if (start == 0 && abandon > 0) {
      const double first = s / static_cast<double>((n + 2) / 3);
      if (first < abandon) return first;
    }
  }
  return s / static_cast<double>(n);
}

namespace {

/// Grid hypotheses whose first third of the score points scores below this share of the best
/// grid score so far are abandoned (they are cut at local_search_ratio anyway).
constexpr double kAbandonShare = 0.5;

/// Samples of a resting pose's view that place a grid hypothesis at most (more: an even share).
constexpr Eigen::Index kFacingSamples = 4000;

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

/// The height prior: how far (m) the part in this resting pose is placed below the plane (0: on
/// it), or nothing when the part's top there cannot be the cluster's.
std::optional<double> Sink(const RestView& view0, double cluster_top,
                           const PriorRegistrationParams& p) {
  // Height prior: the part's top in this resting pose must match the cluster's top.
  // A cluster may lack its top (occluded, or dark and unseen by the sensor): a cluster
  // lower than the part by up to max_top_missing of its height is still tried.
  // Sunk: only a part standing lower than the plane, its top put at the cluster's.
  double sink = 0;
  if (p.sunk) {
    sink = cluster_top - view0.top;
    if (sink > -p.max_height_difference ||
        sink < -std::max(p.max_height_difference, p.max_sink * view0.top))
      return std::nullopt;
  } else if (cluster_top > view0.top + p.max_height_difference ||
             cluster_top <
                 view0.top - std::max(p.max_height_difference, p.max_top_missing * view0.top)) {
    return std::nullopt;
  }
  return sink;
}

/// The grid placement at `yaw` (degrees) of resting pose `rest` (sunk by `sink`), the centroid of
/// the samples facing the camera over the cluster's; nothing when none faces it.
std::optional<core::Pose> PlaceOnCluster(const PreparedCluster& c,
                                         const geometry::RestingPose& rest, const RestView& view0,
                                         Eigen::Index seen_stride, double yaw, double sink) {
  // The samples the camera may see (which of them face it depends on the yaw).
  const core::Points3& seen_p = view0.seen_points;
  const core::Points3& seen_n = view0.seen_normals;
  const Eigen::Index seen = seen_p.cols();
  const double a = yaw * std::numbers::pi / 180;
  core::Pose X = geometry::PlaceOnPlane(rest, 0, 0, a);
  X.translation().z() += sink;
  // Put the centroid of the samples facing the camera (at yaw 0, the view turned back by
  // the yaw) over the cluster's centroid.
  const Eigen::Vector3d view = Eigen::AngleAxisd(-a, Eigen::Vector3d::UnitZ()) * c.view_dir_C;
  Eigen::Vector2d facing = Eigen::Vector2d::Zero();
  int count = 0;
  // (An even share of the samples of a large model: the centroid is the same.)
  for (Eigen::Index i = 0; i < seen; i += seen_stride)
    if (seen_n.col(i).dot(view) > 0.05) facing += seen_p.col(i).head<2>(), ++count;
  if (count == 0) return std::nullopt;
  X.translation().head<2>() += c.centroid - Eigen::Rotation2Dd(a) * (facing / count);
  return X;
}

/// The grid hypotheses of resting pose `r` of `m`, appended to `hyps`; `best_grid` is the best
/// grid score so far (of any model).
void GridOfRest(const PreparedCluster& c, const LibraryModel& m, int r,
                const PriorRegistrationParams& p, std::vector<Hypothesis>& hyps,
                double& best_grid) {
  const geometry::RestingPose& rest = m.resting_poses[static_cast<size_t>(r)];
  const RestView& view0 = m.rest_views[static_cast<size_t>(r)];
  const std::optional<double> sink = Sink(view0, c.top, p);
  if (!sink) return;
  const Eigen::Index seen = view0.seen_points.cols();
  if (seen == 0) return;
  const Eigen::Index seen_stride = std::max<Eigen::Index>(1, seen / kFacingSamples);
  // Size prior: a cluster longer or wider (top view) than the part lying so is not this part
  // (a cluster may be smaller: occluded, or a fragment of it).
  const double size_tolerance = std::max(kSizeTolerance, p.relative_tolerance * m.diameter);
  if (c.size.x() > view0.size.x() + size_tolerance || c.size.y() > view0.size.y() + size_tolerance)
    return;
  for (double yaw = 0; yaw < 360; yaw += p.yaw_step_deg) {
    std::optional<core::Pose> X = PlaceOnCluster(c, rest, view0, seen_stride, yaw, *sink);
    if (!X) continue;
    for (int it = 0; it < p.coarse_shift_iterations; ++it) ShiftXY(c.score_points, m, *X);
    hyps.push_back(
        {r, yaw, *X, Score(c.score_points, m, *X, p.inlier_distance, kAbandonShare * best_grid)});
    best_grid = std::max(best_grid, hyps.back().score);
  }
}

/// The grid hypotheses of every resting pose of `m` tried (max_resting_poses); `cut` when the
/// deadline left some untried.
std::vector<Hypothesis> GridOfModel(const PreparedCluster& c, const LibraryModel& m,
                                    const PriorRegistrationParams& p, double& best_grid,
                                    bool& cut) {
  std::vector<Hypothesis> hyps;
  const int rests = std::min<int>(p.max_resting_poses, static_cast<int>(m.resting_poses.size()));
  for (int r = 0; r < rests; ++r) {
    // Past the deadline the resting poses and models not searched yet stay untried (a large
    // model's grid alone takes long); the hypotheses so far go on.
    if (core::Past(p.deadline)) {
      cut = true;
      break;
    }
    GridOfRest(c, m, r, p, hyps, best_grid);
  }
  return hyps;
}

/// The grid placement is off by up to half a yaw step and a few millimetres: finer yaws and a
/// small grid of shifts around it.
void SearchFiner(const PreparedCluster& c, const LibraryModel& m, const PriorRegistrationParams& p,
                 Hypothesis& hyp) {
  // The yaw to within a quarter of the grid step (turning about the cluster's centroid).
  for (double dyaw = p.yaw_step_deg / 2; dyaw >= p.yaw_step_deg / 4; dyaw /= 2) {
    const core::Pose start = hyp.X_CO;
    const double start_yaw = hyp.yaw_deg;
    for (const double sign : {-1.0, 1.0}) {
      const core::Pose X =
          TurnAbout(c.centroid_C, Eigen::Vector3d::UnitZ(), sign * dyaw * std::numbers::pi / 180) *
          start;
      const double score = Score(c.score_points, m, X, p.inlier_distance);
      if (score > hyp.score) hyp.score = score, hyp.X_CO = X, hyp.yaw_deg = start_yaw + sign * dyaw;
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
        const double score = Score(c.score_points, m, X, p.inlier_distance);
        if (score > hyp.score) hyp.score = score, hyp.X_CO = X;
      }
  }
}

}  // namespace

CoarseSearch SearchRestingPoses(const PreparedCluster& c, const ModelLibrary& library,
                                const PriorRegistrationParams& p) {
  CoarseSearch out;
  out.hypotheses.resize(static_cast<size_t>(library.size()));
  for (int mi = 0; mi < library.size() && !out.budget_cut; ++mi)
    out.hypotheses[static_cast<size_t>(mi)] =
        KeepDiverse(GridOfModel(c, library.model(mi), p, out.best_grid, out.budget_cut), p);
  // The grid placement is off by up to half a yaw step and a few millimetres: search finer yaws and
  // a small grid of shifts for each kept hypothesis that is not far behind the best of any model.
  for (int mi = 0; mi < library.size(); ++mi) {
    for (Hypothesis& hyp : out.hypotheses[static_cast<size_t>(mi)]) {
      if (hyp.score < p.local_search_ratio * out.best_grid) continue;
      if (core::Past(p.deadline)) {  // the grid placement as it is
        out.budget_cut = true;
        break;
      }
      SearchFiner(c, library.model(mi), p, hyp);
      out.best = std::max(out.best, hyp.score);
    }
  }
  return out;
}

}  // namespace stablegrasp::registration
