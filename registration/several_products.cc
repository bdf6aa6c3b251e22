#include "registration/several_products.h"

#include <algorithm>
#include <numeric>
#include <optional>

#include "core/work_clock.h"
#include "perception/segmentation.h"
#include "registration/icp.h"
#include "registration/render_verification.h"
#include "registration/search_context.h"
#include "registration/work_costs.h"

namespace stablegrasp::registration {
namespace {

/// A verified pose and the points of the round's cloud it explains.
struct Candidate {
  PriorRegistration registration;
  std::vector<int> own;
  double value{0};  ///< Own points times the verification's score: what ranks candidates.
};

/// One round's cloud: the points left, as oriented points and their even share for ICP.
struct Round {
  const perception::Cloud& rest;
  core::SurfaceNodes nodes;
  core::Points3 icp_points;
};

/// Indices of the points of `rest` within `distance` of model `m` at X_CO.
std::vector<int> OwnPoints(const perception::Cloud& rest, const LibraryModel& m,
                           const core::Pose& X_CO, double distance) {
  const core::Pose X_OC = X_CO.inverse();
  std::vector<int> own;
  double d2 = 0;
  for (int i = 0; i < rest.size(); ++i)
    if (m.grid.Nearest(X_OC * rest.points.col(i), distance, &d2) >= 0) own.push_back(i);
  core::WorkClock::Charge(kScorePointUs * static_cast<double>(rest.size()));
  return own;
}

/// Model mi's point pair hypotheses in the round, refined, evaluated on their own points; the
/// verified one of higher value than `best` replaces it. Returns false when the deadline
/// passed.
bool BestOfModel(const Round& round, const ModelLibrary& library, int mi, const Observation& obs,
                 const PriorRegistrationParams& p, const SeveralProductsParams& s,
                 std::optional<Candidate>& best) {
  const LibraryModel& m = library.model(mi);
  if (core::Past(p.deadline)) return false;
  const std::vector<PpfPose> poses = library.point_pairs(mi).Match(round.nodes);
  for (size_t k = 0; k < poses.size() && static_cast<int>(k) < p.point_pair_hypotheses; ++k) {
    if (core::Past(p.deadline)) return false;
    IcpParams icp{.max_distance = 3 * p.inlier_distance,
                  .iterations = p.icp_iterations,
                  .planar = false,
                  .deadline = p.deadline};
    core::Pose X = Icp(round.icp_points, m, poses[k].X_SM, icp).X_CO;
    icp.max_distance = p.inlier_distance;
    X = Icp(round.icp_points, m, X, icp).X_CO;
    if (LowestZ(m, X) < -std::max(kBeltContact, p.inlier_distance)) continue;  // through the belt
    std::vector<int> own = OwnPoints(round.rest, m, X, p.inlier_distance);
    // The score is at most 1: a pose with fewer own points than the best's value cannot win.
    if (static_cast<int>(own.size()) < s.min_points || (best && own.size() <= best->value))
      continue;
    const perception::Cloud mine = perception::Subset(round.rest, own);
    PriorRegistration e = EvaluatePose(mine, ClusterPixels(mine, obs), m, mi, X, obs, p);
    Decide(e, p);
    const double value = static_cast<double>(own.size()) * e.score;
    if (!e.found || e.seen < s.min_seen || (best && value <= best->value)) continue;
    e.by_point_pairs = true;
    best = Candidate{std::move(e), std::move(own), value};
  }
  return true;
}

/// `left` without the entries at positions `own` (sorted).
std::vector<int> Without(const std::vector<int>& left, const std::vector<int>& own) {
  std::vector<int> out;
  size_t j = 0;
  for (size_t i = 0; i < left.size(); ++i) {
    if (j < own.size() && own[j] == static_cast<int>(i)) {
      ++j;
      continue;
    }
    out.push_back(left[i]);
  }
  return out;
}

}  // namespace

SeveralProducts RegisterSeveralByPointPairs(const perception::Cloud& cluster,
                                            const ModelLibrary& library, const Observation& obs,
                                            const PriorRegistrationParams& params,
                                            const SeveralProductsParams& several) {
  SeveralProducts out;
  if (cluster.size() < several.min_points) return out;
  const PriorRegistrationParams at_depth = AtClusterDepth(params, cluster, obs);
  perception::Cloud cloud = cluster;
  if (cloud.normals.cols() != cloud.size()) {
    cloud.normals = perception::EstimateNormals(cloud.points, obs.X_CK.translation());
    core::WorkClock::Charge(kNormalPointUs * static_cast<double>(cloud.size()));
  }
  std::vector<int> left(static_cast<size_t>(cloud.size()));
  std::iota(left.begin(), left.end(), 0);
  while (static_cast<int>(out.products.size()) < several.max_products &&
         static_cast<int>(left.size()) >= several.min_points && !out.budget_cut) {
    const perception::Cloud rest = perception::Subset(cloud, left);
    const Round round{rest, {rest.points, rest.normals},
                      rest.points(Eigen::all, EvenShare(rest.size(), kPointPairIcpPoints))};
    // The round ends at its own cap or the deadline, whichever comes first.
    PriorRegistrationParams p = at_depth;
    const auto cap = core::WorkClock::Now() + std::chrono::microseconds(static_cast<int64_t>(
                                                  1e3 * several.max_round_work_ms));
    p.deadline = p.deadline ? std::min(*p.deadline, cap) : cap;
    std::optional<Candidate> best;
    bool in_time = true;
    for (int mi = 0; mi < library.size() && in_time; ++mi)
      in_time = BestOfModel(round, library, mi, obs, p, several, best);
    out.budget_cut = core::Past(at_depth.deadline);
    if (!best) break;
    out.products.push_back(std::move(best->registration));
    left = Without(left, best->own);
  }
  return out;
}

std::vector<int> UnexplainedPoints(const perception::Cloud& cluster, const ModelLibrary& library,
                                   const std::vector<PriorRegistration>& products,
                                   const Observation& obs, const PriorRegistrationParams& params) {
  const double distance = AtClusterDepth(params, cluster, obs).inlier_distance;
  std::vector<uint8_t> explained(static_cast<size_t>(cluster.size()), 0);
  for (const PriorRegistration& r : products)
    if (r.found && r.model >= 0)
      for (const int i : OwnPoints(cluster, library.model(r.model), r.X_CO, distance))
        explained[static_cast<size_t>(i)] = 1;
  std::vector<int> rest;
  for (int i = 0; i < cluster.size(); ++i)
    if (!explained[static_cast<size_t>(i)]) rest.push_back(i);
  return rest;
}

double ExplanationScore(const perception::Cloud& cluster, const ModelLibrary& library,
                        const std::vector<PriorRegistration>& products, const Observation& obs,
                        const PriorRegistrationParams& params) {
  const double distance = AtClusterDepth(params, cluster, obs).inlier_distance;
  std::vector<double> score(static_cast<size_t>(cluster.size()), 0.0);
  for (const PriorRegistration& r : products) {
    if (!r.found || r.model < 0) continue;
    for (const int i : OwnPoints(cluster, library.model(r.model), r.X_CO, distance))
      if (score[static_cast<size_t>(i)] == 0) score[static_cast<size_t>(i)] = std::max(r.score, 1e-9);
  }
  double total = 0;
  for (const double s : score) total += s;
  return total;
}

}  // namespace stablegrasp::registration
