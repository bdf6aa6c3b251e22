#include "pipeline/localization.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <set>

#include "core/error.h"
#include "core/process.h"
#include "datasets/json_io.h"
#include "registration/several_products.h"

namespace stablegrasp::pipeline {
namespace {

using core::Clock;
using nlohmann::json;
constexpr auto Ms = core::MillisecondsSince;

double TopViewGap(const perception::Cloud& a, const perception::Cloud& b, double within) {
  if (a.size() == 0 || b.size() == 0) return std::numeric_limits<double>::infinity();
  const Eigen::Vector2d a_lo = a.points.topRows<2>().rowwise().minCoeff();
  const Eigen::Vector2d a_hi = a.points.topRows<2>().rowwise().maxCoeff();
  const Eigen::Vector2d b_lo = b.points.topRows<2>().rowwise().minCoeff();
  const Eigen::Vector2d b_hi = b.points.topRows<2>().rowwise().maxCoeff();
  if (((b_lo - a_hi).array() > within).any() || ((a_lo - b_hi).array() > within).any())
    return std::numeric_limits<double>::infinity();
  constexpr int kMaxGapPoints = 400;
  const int sa = std::max(1, a.size() / kMaxGapPoints), sb = std::max(1, b.size() / kMaxGapPoints);
  double best2 = std::numeric_limits<double>::infinity();
  for (int i = 0; i < a.size(); i += sa)
    for (int j = 0; j < b.size(); j += sb)
      best2 =
          std::min(best2, (a.points.col(i).head<2>() - b.points.col(j).head<2>()).squaredNorm());
  return std::sqrt(best2);
}

int CountFound(const std::vector<registration::PriorRegistration>& results) {
  return static_cast<int>(std::count_if(results.begin(), results.end(),
                                        [](const auto& r) { return r.found; }));
}
// Registered and not explained (skipped and budget-cut clusters are not counted).
int CountUnexplained(const std::vector<registration::PriorRegistration>& results) {
  return static_cast<int>(std::count_if(results.begin(), results.end(), [](const auto& r) {
    return !r.found && !r.skipped && !r.budget_cut;
  }));
}

// One segmentation cluster's registration: its products, the ms they took and how many of the
// segmentation's clusters it was made of (LocalizeParams::merge_gap).
struct ClusterResults {
  std::vector<registration::PriorRegistration> results;
  double ms{0};
  int joined{1};
};

// LocalizeParams::merge_gap: a cluster with unexplained points and a cluster within `gap` of it
// (top view) are registered together; when the union finds at least as many products and leaves
// fewer unexplained, the two clusters become one (in the segmentation too). Pairs are tried once.
void MergeApartSurfaces(perception::Segmentation& seg, std::vector<ClusterResults>& per_cluster,
                        const registration::ModelLibrary& library,
                        const registration::Observation& obs,
                        const registration::PriorRegistrationParams& rp, double gap) {
  auto skipped = [](const std::vector<registration::PriorRegistration>& results) {
    return std::any_of(results.begin(), results.end(),
                       [](const auto& r) { return r.skipped || r.budget_cut; });
  };
  // A cluster is known by its first pixel and its size (a union keeps its first cluster's pixel);
  // a pair by its two clusters in either order.
  using Identity = std::pair<int, int>;
  auto identity = [&](int c) {
    const perception::Cloud& cloud = seg.clusters[static_cast<size_t>(c)];
    return Identity(cloud.pixels.empty() ? -1 : cloud.pixels.front(), cloud.size());
  };
  std::set<std::pair<Identity, Identity>> tried;
  for (bool again = true; again;) {
    again = false;
    const int n = static_cast<int>(seg.clusters.size());
    for (int a = 0; a < n && !again; ++a) {
      const auto& ra = per_cluster[static_cast<size_t>(a)].results;
      if (CountUnexplained(ra) == 0 || skipped(ra)) continue;
      for (int b = 0; b < n && !again; ++b) {
        const auto& rb = per_cluster[static_cast<size_t>(b)].results;
        if (b == a || skipped(rb) || core::Past(rp.deadline)) continue;
        if (!tried.insert(std::minmax(identity(a), identity(b))).second) continue;
        const perception::Cloud& ca = seg.clusters[static_cast<size_t>(a)];
        const perception::Cloud& cb = seg.clusters[static_cast<size_t>(b)];
        if (TopViewGap(ca, cb, gap) > gap) continue;
        const auto t0 = Clock::now();
        ClusterResults both;
        both.results =
            registration::RegisterTouching(perception::Concatenate(ca, cb), library, obs, rp);
        const double ms = Ms(t0);
        const bool better =
            CountFound(both.results) >= CountFound(ra) + CountFound(rb) &&
            CountUnexplained(both.results) < CountUnexplained(ra) + CountUnexplained(rb);
        ClusterResults& first = per_cluster[static_cast<size_t>(a)];
        if (!better) {
          first.ms += ms;
          continue;
        }
        const ClusterResults& second = per_cluster[static_cast<size_t>(b)];
        both.ms = first.ms + second.ms + ms;
        both.joined = first.joined + second.joined;
        const int keep = perception::MergeClusters(seg, a, b);
        per_cluster.erase(per_cluster.begin() + b);
        per_cluster[static_cast<size_t>(keep)] = std::move(both);
        again = true;
      }
    }
  }
}

}  // namespace

namespace {

/// What reading an image, its cell frame and its segmentation count against its time budget: a
/// fixed cost per pixel (their wall time would make the budget depend on the machine's load).
constexpr double kPreRegistrationUsPerPixel = 0.3;
/// Registration aims this early within its budget: what runs after a deadline is seen (the last
/// render, the pose's evaluation, writing the results) still takes work.
constexpr double kDeadlineSlack = 0.95;
/// The wall-clock safety net: registration stops at this many times the image's budget of wall
/// time, whatever work it has counted (a machine far slower than the reference, or overloaded).
constexpr double kWallCapFactor = 5;

/// Segmentation in the cell frame, and the sensor profile (fitted to the plane with "fit").
void Segment(const datasets::SceneView& view, const core::Pose& X_CK,
             const perception::PartSizes& sizes, const LocalizeParams& p, SceneLocalization& out) {
  const auto seg_start = Clock::now();
  out.sensor = perception::SensorProfile::Named(p.sensor);
  perception::SegmentationParams sp = perception::ForParts(sizes, p.segmentation);
  sp.sensor = out.sensor;
  if (view.cell) sp.LimitToBelt(view.cell->belt.width, view.cell->belt.length);
  if (view.cell && view.cell->belt.bin)
    sp.LimitToBin(view.cell->belt.bin->width, view.cell->belt.bin->depth);
  out.segmentation = perception::SegmentScene(view.depth, view.camera, X_CK, sp, &view.gray);
  out.segment_ms = Ms(seg_start);
  if (p.sensor == "fit" && out.segmentation.belt_found) {
    // The plane's residuals at its distance from the camera give the axial noise there.
    const Eigen::Vector4d& q = out.segmentation.plane;
    const double distance = std::abs(q.head<3>().dot(X_CK.translation()) + q.w());
    out.sensor = perception::SensorProfile::Fit(out.sensor, distance, out.segmentation.plane_rms,
                                                0.5 * (view.camera.fx + view.camera.fy));
  }
}

core::Clock::time_point After(core::Clock::time_point t, double ms) {
  return t + std::chrono::microseconds(static_cast<int64_t>(1e3 * ms));
}

/// A cluster's share of `left` ms by its points among the points still to come.
double PointsShare(double left, double points, double points_left) {
  return left * points / std::max(1.0, points_left);
}

/// The registration of an image's clusters, on the work clock (core::WorkClock): the budget is
/// counted in work, so it ends at the same step at any load.
struct ClusterRegistration {
  const registration::ModelLibrary& library;
  const registration::Observation& obs;
  const LocalizeParams& p;
  registration::PriorRegistrationParams rp;
  std::vector<double> area;  ///< Seen, per cluster (m^2).
  double smallest_face{0};
  double budget_ms{0};  ///< Of work, for all clusters.
  core::Clock::time_point start{};  ///< On the work clock.

  bool Small(size_t c) const { return area[c] < p.min_cluster_share * smallest_face; }
  /// This cluster may use its share of what is left by its points among the clusters still to
  /// come (a touching cluster of four products needs more than a single one), and at least a
  /// tenth of the budget.
  double ShareMs(const std::vector<perception::Cloud>& clusters, size_t c) const {
    double points_left = 0;
    for (size_t d = c; d < clusters.size(); ++d) points_left += Small(d) ? 0 : clusters[d].size();
    const double left = budget_ms - core::WorkClock::MillisecondsSince(start);
    const double share = PointsShare(left, clusters[c].size(), points_left);
    return std::max(share, std::min(left, 0.1 * p.time_budget_ms));
  }
  std::vector<registration::PriorRegistration> Register(
      const std::vector<perception::Cloud>& clusters, size_t c) {
    registration::PriorRegistration r;
    if (Small(c)) {
      char buf[200];
      std::snprintf(buf, sizeof(buf),
                    "skipped: %.0f mm^2 seen, too small to be any model (under %.0f %% of the "
                    "smallest model face, %.0f mm^2)",
                    1e6 * area[c], 100 * p.min_cluster_share, 1e6 * smallest_face);
      r.reason = buf;
      r.skipped = true;
      return {r};
    }
    const bool budget = p.time_budget_ms > 0;
    if (budget && (core::WorkClock::MillisecondsSince(start) >= budget_ms ||
                   core::WorkClock::CapPassed())) {
      r.reason = "not registered: the image's time budget (--time-budget-ms " +
                 std::to_string(static_cast<int>(p.time_budget_ms)) + ") ran out";
      r.budget_cut = true;
      return {r};
    }
    if (budget) rp.deadline = After(core::WorkClock::Now(), ShareMs(clusters, c));
    return registration::RegisterTouching(clusters[c], library, obs, rp);
  }
};

/// A found product scoring less than this (the verification's likelihood; a right resting pose
/// scores about 0.8) leaves its cluster in doubt: a resting pose fits a product tilted in a pile
/// only roughly, and free poses may explain the cluster better.
constexpr double kConvincingScore = 0.7;

/// What the point pair pass does with a cluster: nothing (explained convincingly, or skipped as
/// too small), register it (nothing of it found), or try to explain it better (in doubt).
enum class PointPairTask { kNone, kOpen, kDoubtful };

PointPairTask TaskOf(const std::vector<registration::PriorRegistration>& results) {
  if (results.empty() ||
      std::any_of(results.begin(), results.end(), [](const auto& r) { return r.skipped; }))
    return PointPairTask::kNone;
  if (CountFound(results) == 0) return PointPairTask::kOpen;
  const bool doubt = std::any_of(results.begin(), results.end(), [](const auto& r) {
    return r.found && !r.by_point_pairs && r.score < kConvincingScore;
  });
  return doubt ? PointPairTask::kDoubtful : PointPairTask::kNone;
}

/// One cluster by point pairs: an open one as one product, else as several in any poses. One in
/// doubt keeps its convincing products, and the points they leave are explained as several; the
/// doubtful products are replaced when that explains the cluster better (ExplanationScore).
void PointPairsOf(const perception::Cloud& cluster, PointPairTask task,
                  const registration::ModelLibrary& library, const registration::Observation& obs,
                  const registration::PriorRegistrationParams& q,
                  std::vector<registration::PriorRegistration>& results) {
  if (task == PointPairTask::kOpen) {
    registration::PriorRegistration r = registration::RegisterByPointPairs(cluster, library, obs, q);
    if (r.found) {
      results = {r};
      return;
    }
  }
  std::vector<registration::PriorRegistration> kept;
  for (const auto& r : results)
    if (r.found && (r.by_point_pairs || r.score >= kConvincingScore)) kept.push_back(r);
  const perception::Cloud rest = perception::Subset(
      cluster, registration::UnexplainedPoints(cluster, library, kept, obs, q));
  registration::SeveralProducts several =
      registration::RegisterSeveralByPointPairs(rest, library, obs, q);
  if (several.products.empty()) return;
  for (auto& r : several.products) kept.push_back(std::move(r));
  if (task == PointPairTask::kOpen ||
      registration::ExplanationScore(cluster, library, kept, obs, q) >
          registration::ExplanationScore(cluster, library, results, obs, q))
    results = std::move(kept);
}

/// The clusters that neither a resting pose, a split, a merge nor the feature fallback explains
/// (none of their products found, none skipped as too small; a search the budget cut short
/// included), or explain only in doubt (TaskOf), tried with point pair features last: a 6-DoF fit
/// explains a fragment more easily than the constrained searches, so it comes after them (a
/// product seen as two clusters is the merge's, not a free pose's).
void PointPairPass(const std::vector<perception::Cloud>& clusters,
                   std::vector<ClusterResults>& per_cluster,
                   const registration::ModelLibrary& library,
                   const registration::Observation& obs,
                   const registration::PriorRegistrationParams& rp) {
  std::vector<std::pair<size_t, PointPairTask>> tasks;
  double points_left = 0;
  for (size_t c = 0; c < clusters.size(); ++c) {
    const PointPairTask task = TaskOf(per_cluster[c].results);
    if (task == PointPairTask::kNone) continue;
    tasks.emplace_back(c, task);
    points_left += clusters[c].size();
  }
  for (const auto& [c, task] : tasks) {
    if (core::Past(rp.deadline)) break;
    // With a budget, each cluster its share of what is left by its points.
    registration::PriorRegistrationParams q = rp;
    if (rp.deadline) {
      const double left = std::chrono::duration<double, std::milli>(*rp.deadline -
                                                                    core::WorkClock::Now())
                              .count();
      q.deadline = std::min(*rp.deadline,
                            After(core::WorkClock::Now(),
                                  PointsShare(left, clusters[c].size(), points_left)));
    }
    points_left -= clusters[c].size();
    const auto t0 = Clock::now();
    PointPairsOf(clusters[c], task, library, obs, q, per_cluster[c].results);
    per_cluster[c].ms += Ms(t0);
  }
}

/// Every cluster registered (touching products split, apart surfaces merged) into `out`.
void RegisterClusters(const registration::ModelLibrary& library,
                      const registration::Observation& obs, const perception::PartSizes& sizes,
                      const datasets::SceneView& view, const LocalizeParams& p,
                      SceneLocalization& out) {
  const auto wall_start = Clock::now();
  const bool budget = p.time_budget_ms > 0;
  core::WorkClock::Scope work(budget ? std::optional(After(wall_start, kWallCapFactor *
                                                                           p.time_budget_ms))
                                     : std::nullopt);
  const auto& clusters = out.segmentation.clusters;
  ClusterRegistration reg{library, obs, p, p.registration, {}, 0, 0, {}};
  reg.rp.sensor = out.sensor;
  reg.rp.point_pair_fallback = false;  // after the merge (PointPairPass)
  // Point pairs supersede the FPFH fallback (more tilted parts found, in less time): it stays
  // for a run without them.
  reg.rp.feature_fallback = p.registration.feature_fallback && !p.registration.point_pair_fallback;
  // A cluster whose seen area is under min_cluster_share of the smallest face of every model's
  // bounding box is too small to be any of them (a speck, a fragment of clutter): skipped.
  reg.smallest_face = sizes.smallest_face;
  reg.area.assign(clusters.size(), 0.0);
  for (const perception::Segment& s : out.segmentation.segments)
    reg.area[static_cast<size_t>(s.cluster)] += s.area;
  const double pixels = static_cast<double>(view.depth.width) * view.depth.height;
  const double image_ms =
      kDeadlineSlack * p.time_budget_ms - 1e-3 * kPreRegistrationUsPerPixel * pixels;
  reg.budget_ms = image_ms;
  if (budget) reg.rp.max_product_ms = kDeadlineSlack * p.max_product_share * p.time_budget_ms;
  reg.start = core::WorkClock::Now();
  std::vector<ClusterResults> per_cluster(clusters.size());
  for (size_t c = 0; c < clusters.size(); ++c) {
    const auto t0 = Clock::now();
    per_cluster[c].results = reg.Register(clusters, c);
    per_cluster[c].ms = Ms(t0);
  }
  if (p.merge_gap > 0) {
    registration::PriorRegistrationParams mp = reg.rp;
    mp.deadline.reset();
    if (budget) mp.deadline = After(reg.start, reg.budget_ms);
    MergeApartSurfaces(out.segmentation, per_cluster, library, obs, mp, p.merge_gap);
  }
  if (p.registration.point_pair_fallback) {
    registration::PriorRegistrationParams pp = reg.rp;
    pp.deadline.reset();
    if (budget) pp.deadline = After(reg.start, image_ms);
    PointPairPass(clusters, per_cluster, library, obs, pp);
  }
  for (size_t c = 0; c < clusters.size(); ++c) {  // the segmentation's, merged by now
    const std::vector<registration::PriorRegistration>& results = per_cluster[c].results;
    const double ms = per_cluster[c].ms / static_cast<double>(std::max<size_t>(1, results.size()));
    for (size_t part = 0; part < results.size(); ++part)
      out.objects.push_back({static_cast<int>(c), static_cast<int>(part),
                             static_cast<int>(results.size()), clusters[c].size(), results[part],
                             ms, per_cluster[c].joined});
  }
  out.register_ms = Ms(wall_start);
  out.work_ms = 1e-3 * work.spent_us();
  out.wall_cap_hit = work.cap_hit();
}

}  // namespace

SceneLocalization LocalizeScene(const datasets::SceneView& view, const core::Pose& X_CK,
                                const registration::ModelLibrary& library,
                                const LocalizeParams& p) {
  SceneLocalization out;
  const perception::PartSizes sizes = registration::SizesOf(library);
  Segment(view, X_CK, sizes, p, out);
  const registration::Observation obs{&view.depth, view.camera, X_CK,
                                      &out.segmentation.segment_labels};
  RegisterClusters(library, obs, sizes, view, p, out);
  return out;
}

nlohmann::json LocalizedObjectToJson(const LocalizedObject& object,
                                     const registration::ModelLibrary& library,
                                     const core::Pose& X_CK) {
  const registration::PriorRegistration& r = object.registration;
  json o = {{"cluster", object.cluster},
            {"part", object.part},
            {"parts", object.parts},
            {"points", object.points},
            {"found", r.found},
            {"fitness", r.fitness},
            {"inlier_rmse", r.rmse},
            {"verification",
             {{"explained", r.explained}, {"contradicted", r.contradicted}, {"missed", r.missed},
              {"seen", r.seen}}},
            {"score", r.score},
            {"runner_up_score", r.runner_up_score},
            {"alignment", r.by_point_pairs ? "point_pairs" : r.by_features ? "features" : "resting_pose"},
            {"time_ms", object.time_ms},
            {"stage_ms",
             {{"search", r.times.search},
              {"icp", r.times.icp},
              {"verify", r.times.verify},
              {"features", r.times.features}}}};
  if (!r.by_features && !r.by_point_pairs && r.resting_pose >= 0) {
    o["resting_pose"] = r.resting_pose;
    o["tilt_deg"] = r.tilt_deg;
  }
  if (r.model >= 0) {
    const registration::LibraryModel& m = library.model(r.model);
    o["obj_id"] = r.found ? json(m.obj_id) : json(nullptr);
    o["best_model"] = m.name;
    o["X_CO"] = datasets::PoseToJson(r.X_CO);
    o["X_KO"] = datasets::PoseToJson(X_CK.inverse() * r.X_CO);
    // Other poses that explain the depth about as well (PriorRegistration::alternatives).
    json alternatives = json::array();
    for (const core::Pose& X : r.alternatives) alternatives.push_back(datasets::PoseToJson(X));
    o["alternative_X_CO"] = alternatives;
  }
  if (!r.found) o["reason"] = r.reason.empty() ? "unknown" : r.reason;
  if (r.budget_cut) o["budget_cut"] = true;
  if (r.skipped) o["skipped"] = true;
  if (object.joined_clusters > 1) o["joined_clusters"] = object.joined_clusters;
  return o;
}

FramedLocalization LocalizeInCellFrame(const datasets::SceneView& view,
                                       const CellFrameParams& frame,
                                       const registration::ModelLibrary& library,
                                       const LocalizeParams& params) {
  FramedLocalization out;
  const auto start = Clock::now();
  out.cell = ChooseCellFrame(view, frame);
  out.frame_ms = Ms(start);
  out.localization = LocalizeScene(view, out.cell.X_CK, library, params);
  if (!out.localization.segmentation.belt_found && frame.source == "auto" &&
      out.cell.source == "world") {
    // The dataset's world is not level with the table: measure the plane instead.
    const auto plane_start = Clock::now();
    CellFrame plane = PlaneCellFrame(view, frame.plane_distance);
    plane.report["note"] = "the world frame (cam_R_w2c) shows no horizontal plane";
    out.cell = plane;
    out.frame_ms += Ms(plane_start);
    out.localization = LocalizeScene(view, out.cell.X_CK, library, params);
  }
  return out;
}

}  // namespace stablegrasp::pipeline
