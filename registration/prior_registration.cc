#include "registration/prior_registration.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/error.h"
#include "core/process.h"
#include "perception/segmentation.h"
#include "registration/coarse_search.h"
#include "core/work_clock.h"
#include "registration/feature_registration.h"
#include "registration/work_costs.h"
#include "registration/icp.h"
#include "registration/image_refinement.h"
#include "registration/render_verification.h"
#include "registration/search_context.h"

namespace stablegrasp::registration {

std::vector<Eigen::Index> EvenShare(Eigen::Index n, Eigen::Index most) {
  const Eigen::Index k = std::max<Eigen::Index>(1, n / std::max<Eigen::Index>(1, most));
  std::vector<Eigen::Index> out;
  out.reserve(static_cast<size_t>((n + k - 1) / k));
  for (Eigen::Index i = 0; i < n; i += k) out.push_back(i);
  return out;
}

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

PreparedCluster PrepareCluster(const perception::Cloud& cluster, const Observation& obs,
                               const PriorRegistrationParams& p) {
  PreparedCluster c;
  c.cloud = &cluster;
  // Coarse-score subsample.
  c.score_points = cluster.points(Eigen::all, EvenShare(cluster.size(), p.score_points));
  c.centroid = cluster.points.topRows<2>().rowwise().mean();
  c.centroid_C = Eigen::Vector3d(c.centroid.x(), c.centroid.y(), 0);  // on the belt
  c.view_dir_C = (obs.X_CK.translation() - cluster.points.rowwise().mean()).normalized();
  std::vector<double> heights(static_cast<size_t>(cluster.size()));
  for (int i = 0; i < cluster.size(); ++i) heights[static_cast<size_t>(i)] = cluster.points(2, i);
  std::nth_element(heights.begin(),
                   heights.begin() + static_cast<long>(0.98 * (heights.size() - 1)), heights.end());
  c.top = heights[static_cast<size_t>(0.98 * (heights.size() - 1))];  // robust to outliers
  c.size = TopViewSize(cluster.points.topRows<2>(), 0.01);
  c.pixels = ClusterPixels(cluster, obs);
  // ICP of every hypothesis on at most icp_points points; the chosen pose is polished on all.
  c.thinned = cluster.size() / std::max(1, p.icp_points) > 1;
  c.icp_points = cluster.points(Eigen::all, EvenShare(cluster.size(), p.icp_points));
  // The polish (and the 6-DoF refinement) use every point of a cluster up to kPolishPoints, an even
  // share of a denser one (a large part close to a long-focal camera has 10^4-10^5).
  c.polish_points = cluster.points(Eigen::all, EvenShare(cluster.size(), kPolishPoints));
  return c;
}

core::Pose SearchContext::TimedIcp(const core::Points3& pts, const LibraryModel& m,
                                   const core::Pose& X, bool planar) const {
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
}

PriorRegistration SearchContext::Evaluate(int mi, const core::Pose& X) const {
  const auto t0 = core::Clock::now();
  PriorRegistration e =
      EvaluatePose(*cluster.cloud, cluster.pixels, library.model(mi), mi, X, obs, p);
  times.verify += core::MillisecondsSince(t0);
  return e;
}

void SearchContext::Record(const PriorRegistration& e) const {
  best_score[static_cast<size_t>(e.model)] =
      std::max(best_score[static_cast<size_t>(e.model)], e.score);
}

namespace {

/// Points a cluster is thinned to before its features are computed.
constexpr int kFeaturePoints = 4000;
/// The likelihood score a feature-aligned pose needs (a right resting pose scores about 0.8).
constexpr double kFeatureMinScore = 0.7;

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

/// A hypothesis after ICP, evaluated.
struct Refined {
  double key{0};  ///< Score plus the resting pose's prior.
  PriorRegistration result;
};

/// Only hypotheses that score near the best of all models before ICP are refined: ICP on the
/// cluster's icp_points, then evaluated; the best key first. `cut` when the deadline left some.
std::vector<Refined> RefineByIcp(const SearchContext& s, const CoarseSearch& coarse, bool& cut) {
  const PriorRegistrationParams& p = s.p;
  std::vector<Refined> refined;
  for (int mi = 0; mi < s.library.size(); ++mi) {
    const LibraryModel& m = s.library.model(mi);
    for (const Hypothesis& hyp : coarse.hypotheses[static_cast<size_t>(mi)]) {
      if (hyp.score < p.refine_score_ratio * coarse.best) continue;
      if (core::Past(p.deadline)) {
        cut = true;
        break;
      }
      PriorRegistration e =
          s.Evaluate(mi, s.TimedIcp(s.cluster.icp_points, m, hyp.X_CO, p.planar_icp));
      e.resting_pose = hyp.rest;
      s.Record(e);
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
  return refined;
}

struct Finalists {
  PriorRegistration winner;  ///< The finalist of the highest key (a default result: none).
  double best_key{-std::numeric_limits<double>::infinity()};
  std::vector<std::pair<double, PriorRegistration>>
      finished;  ///< (key, finalist), for alternatives.
};

/// The best few (image_refine_candidates): polished by ICP on every point, then on the image; the
/// best after that wins. `cut` when the deadline left some.
Finalists PolishFinalists(const SearchContext& s, const std::vector<Refined>& refined, bool& cut) {
  const PriorRegistrationParams& p = s.p;
  Finalists f;
  const size_t finalists =
      std::min(refined.size(), static_cast<size_t>(std::max(1, p.image_refine_candidates)));
  for (size_t k = 0; k < finalists; ++k) {
    if (core::Past(p.deadline)) {  // the best refined hypothesis, evaluated already, when no
      cut = true;                  // finalist was
      if (k == 0) f.winner = refined[0].result;
      break;
    }
    const PriorRegistration& c = refined[k].result;
    const LibraryModel& m = s.library.model(c.model);
    core::Pose X = c.X_CO;
    if (s.cluster.thinned) X = s.TimedIcp(s.cluster.polish_points, m, X, p.planar_icp);
    const auto refine_start = core::Clock::now();
    if (p.image_refine_candidates > 0)
      X = RefineOnImage(m, X, s.obs, s.cluster.pixels, s.cluster.centroid_C, p.sensor, p.deadline);
    s.times.verify += core::MillisecondsSince(refine_start);
    PriorRegistration e = s.Evaluate(c.model, X);
    e.resting_pose = c.resting_pose;
    s.Record(e);
    const double key = e.score + (refined[k].key - c.score);
    f.finished.emplace_back(key, e);
    if (key > f.best_key) f.best_key = key, f.winner = std::move(e);
  }
  return f;
}

/// The other finalists of the winner's model that the likelihood cannot tell from it: verified,
/// within kAlternativeKeyGap of its key and turned or moved from it (a blob lying upside down,
/// an extrusion turned over).
void AddAlternatives(Finalists& f, const PriorRegistrationParams& p) {
  PriorRegistration& out = f.winner;
  for (auto& [key, e] : f.finished) {
    Decide(e, p);
    if (!e.found || e.model != out.model || key < f.best_key - kAlternativeKeyGap) continue;
    const double turn = Turn(e.X_CO, out.X_CO);
    if (turn * 180 / std::numbers::pi > kAlternativeMinTurnDeg ||
        (e.X_CO.translation() - out.X_CO.translation()).norm() > kAlternativeMinShift)
      out.alternatives.push_back(e.X_CO);
  }
}

/// The winner's verdict: the best score of any other model, the thresholds and the time budget.
void Conclude(PriorRegistration& out, const std::vector<double>& best_score, bool cut,
              const PriorRegistrationParams& p) {
  for (int mi = 0; mi < static_cast<int>(best_score.size()); ++mi)
    if (mi != out.model)
      out.runner_up_score = std::max(out.runner_up_score, best_score[static_cast<size_t>(mi)]);
  Decide(out, p);
  out.budget_cut = cut;
  if (cut && !out.found) out.reason += " (the time budget cut the search short)";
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
  const PreparedCluster prepared = PrepareCluster(cluster, obs, p);
  RegistrationTimes times;
  std::vector<double> best_score(static_cast<size_t>(library.size()), 0.0);
  const SearchContext s{prepared, library, obs, p, times, best_score};
  const auto search_start = core::Clock::now();
  const CoarseSearch coarse = SearchRestingPoses(prepared, library, p);
  times.search = core::MillisecondsSince(search_start);  // the grid and local search so far
  bool cut = coarse.budget_cut;                          // the budget ended a search early
  Finalists finalists = PolishFinalists(s, RefineByIcp(s, coarse, cut), cut);
  AddAlternatives(finalists, p);
  out = TryTilt(s, ResolveTwins(s, std::move(finalists.winner)));
  Conclude(out, best_score, cut, p);
  out.times = times;
  return out;
}

namespace {

/// The cluster's points thinned for its features and their normals: the cluster's own or, without
/// them, estimated. Nothing when the estimate left too little of the time budget for the rest.
std::optional<std::pair<core::Points3, core::Points3>> FeaturePoints(
    const perception::Cloud& cluster, const Observation& obs, const PriorRegistrationParams& p) {
  // Features are computed on voxels of a few millimetres: a dense cluster (a large part, a long
  // focal length) is thinned to about kFeaturePoints evenly first, normals included.
  const std::vector<Eigen::Index> keep = EvenShare(cluster.size(), kFeaturePoints);
  core::Points3 points = cluster.points(Eigen::all, keep);
  if (cluster.normals.cols() == cluster.size()) {
    core::Points3 normals = cluster.normals(Eigen::all, keep);
    return std::pair{std::move(points), std::move(normals)};
  }
  core::Points3 normals = perception::EstimateNormals(points, obs.X_CK.translation(),
                                                      std::max(0.005, 2.5 * MedianSpacing(points)));
  const double normals_us = kNormalPointUs * static_cast<double>(points.cols());
  core::WorkClock::Charge(normals_us);
  // The histograms that follow search the same neighbourhoods as the normals and take about as
  // long or longer (docs/results.md, "Code comments"): started with less time left than twice
  // what the normals took, they would end past the deadline and leave nothing to align with.
  if (p.deadline &&
      core::WorkClock::Now() + std::chrono::microseconds(static_cast<int64_t>(2 * normals_us)) >
          *p.deadline)
    return std::nullopt;
  return std::pair{std::move(points), std::move(normals)};
}

/// The cluster's features with each model's voxel and radius (one set for all the catalogue's).
class ClusterFeatures {
 public:
  ClusterFeatures(const core::Points3& points, const core::Points3& normals, int models)
      : points_(points), normals_(normals) {
    targets_.reserve(static_cast<size_t>(models));  // references stay valid
  }
  const PointFeatures& For(const FeatureParams& fp) {
    for (const auto& [q, f] : targets_)
      if (q.voxel == fp.voxel && q.feature_radius == fp.feature_radius) return f;
    core::WorkClock::Charge(kFeaturePointUs * static_cast<double>(points_.cols()));
    targets_.emplace_back(fp, ComputeFeatures(points_, normals_, fp));
    return targets_.back().second;
  }

 private:
  const core::Points3& points_;
  const core::Points3& normals_;
  std::vector<std::pair<FeatureParams, PointFeatures>> targets_;
};

/// Every model's features aligned to the cluster's, each alignment refined by 6-DoF ICP and
/// evaluated: the best pose on the belt (by score), not decided yet.
PriorRegistration BestFeaturePose(const perception::Cloud& cluster, ClusterFeatures& features,
                                  const ModelLibrary& library, const Observation& obs,
                                  const PriorRegistrationParams& p) {
  PriorRegistration out;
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
    const PointFeatures& target = features.For(m.feature_params);
    core::WorkClock::Charge(kAlignmentUs);
    for (const FeatureAlignment& a : AlignFeatures(m.features, target, ap)) {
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
  return out;
}

}  // namespace

namespace {

/// Model mi's strongest point pair poses, each refined by 6-DoF ICP and evaluated: the best by
/// score (not decided yet) into `out`.
void BestPointPairPose(const perception::Cloud& cluster, const core::SurfaceNodes& scene,
                       const core::Points3& icp_points, const std::vector<int>& pixels,
                       const ModelLibrary& library, int mi, const Observation& obs,
                       const PriorRegistrationParams& p, PriorRegistration& out, double& best) {
  const LibraryModel& m = library.model(mi);
  const std::vector<PpfPose> poses = library.point_pairs(mi).Match(scene);
  for (size_t k = 0; k < poses.size() && static_cast<int>(k) < p.point_pair_hypotheses; ++k) {
    if (core::Past(p.deadline)) {
      out.budget_cut = true;
      return;
    }
    IcpParams coarse{.max_distance = 3 * p.inlier_distance,
                     .iterations = p.icp_iterations,
                     .planar = false,
                     .deadline = p.deadline};
    core::Pose X = Icp(icp_points, m, poses[k].X_SM, coarse).X_CO;
    coarse.max_distance = p.inlier_distance;
    X = Icp(icp_points, m, X, coarse).X_CO;
    // Through the belt by more than the fit tolerates (the inlier distance at the cluster's
    // depth): not there.
    if (LowestZ(m, X) < -std::max(kBeltContact, p.inlier_distance)) continue;
    PriorRegistration e = EvaluatePose(cluster, pixels, m, mi, X, obs, p);
    if (e.score > best) best = e.score, out = std::move(e);
  }
}

}  // namespace

PriorRegistration RegisterByPointPairs(const perception::Cloud& cluster,
                                       const ModelLibrary& library, const Observation& obs,
                                       const PriorRegistrationParams& params) {
  const PriorRegistrationParams p = AtClusterDepth(params, cluster, obs);
  const auto start = core::Clock::now();
  PriorRegistration out;
  if (cluster.size() < 10) {
    out.reason = "cluster too small to register";
    out.by_point_pairs = true;
    return out;
  }
  // Oriented points at the sensor's resolution (the votes are over thinned points, but each
  // normal needs its full neighbourhood).
  const bool own_normals = cluster.normals.cols() == cluster.size();
  const core::SurfaceNodes scene{
      cluster.points, own_normals
                          ? cluster.normals
                          : perception::EstimateNormals(cluster.points, obs.X_CK.translation())};
  if (!own_normals) core::WorkClock::Charge(kNormalPointUs * static_cast<double>(cluster.size()));
  // ICP on an even share of the points (a large cluster holds 10^4 of them; the pose is as well
  // determined by a few thousand).
  const core::Points3 icp_points =
      cluster.points(Eigen::all, EvenShare(cluster.size(), kPointPairIcpPoints));
  const std::vector<int> pixels = ClusterPixels(cluster, obs);
  const double cluster_length = TopViewSize(cluster.points.topRows<2>(), 0.01).x();
  double best = -std::numeric_limits<double>::infinity();
  for (int mi = 0; mi < library.size() && !out.budget_cut; ++mi)
    if (cluster_length <= library.model(mi).diameter + kSizeTolerance)
      BestPointPairPose(cluster, scene, icp_points, pixels, library, mi, obs, p, out, best);
  Decide(out, p);
  if (out.model < 0) out.reason = "no model's point pairs explain the cluster";
  out.by_point_pairs = true;
  out.times = {};
  out.times.features = core::MillisecondsSince(start);
  return out;
}

PriorRegistration RegisterByFeatures(const perception::Cloud& cluster, const ModelLibrary& library,
                                     const Observation& obs,
                                     const PriorRegistrationParams& params) {
  const PriorRegistrationParams p = AtClusterDepth(params, cluster, obs);
  const auto start = core::Clock::now();
  PriorRegistration out;
  out.by_features = true;
  if (cluster.size() < 10) {
    out.reason = "cluster too small to register";
    return out;
  }
  const auto points = FeaturePoints(cluster, obs, p);
  if (!points) {
    out.budget_cut = true;
    out.reason = "feature alignment not tried: too little of the time budget left";
    out.times.features = core::MillisecondsSince(start);
    return out;
  }
  ClusterFeatures features(points->first, points->second, library.size());
  out = BestFeaturePose(cluster, features, library, obs, p);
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

}  // namespace stablegrasp::registration
