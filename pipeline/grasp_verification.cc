// run's verification of a planned grasp (VerifyGrasp): the checks the planner did not make.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include "grasp/depth_clearance.h"
#include "grasp/landing.h"
#include "pipeline/run_stages.h"

namespace stablegrasp::pipeline {
namespace {

using nlohmann::json;

constexpr double kLandingTolerance = 0.001;  // m, from the planned contact along the approach

/// The finger whose landed contact normal turned most from its planned one (the first of equals).
int MostTurnedFinger(const std::vector<grasp::FingertipLanding>& landed,
                     const core::Points3& planned_normals) {
  int finger = 0;
  double most = -1;
  for (size_t i = 0; i < landed.size(); ++i) {
    const double turn = 1 - landed[i].normal.dot(planned_normals.col(static_cast<Eigen::Index>(i)));
    if (turn > most) most = turn, finger = static_cast<int>(i);
  }
  return finger;
}

/// The grasp's closure where its fingertips landed (grasp::LandFingertips) on `geometry`:
/// `failed` is -1 when every finger touched it and the grasp closes, else the first finger that
/// landed elsewhere (`off_object`) or, closure lost, the one whose normal turned most from
/// `planned_normals`.
struct LandedClosure {
  int failed{-1};
  bool off_object{false};
  double epsilon{-1};  ///< Where all landed on it; -1 otherwise.
  double ssm{0};       ///< m, likewise (0 otherwise).
};
LandedClosure ClosureWhereLanded(const std::vector<grasp::FingertipLanding>& landed, int geometry,
                                 const core::Points3& planned_normals,
                                 const Eigen::Vector3d& center_of_mass,
                                 const grasp::HoldParams& hold) {
  LandedClosure out;
  for (size_t i = 0; i < landed.size(); ++i)
    if (landed[i].outcome != grasp::Landing::kTouched || landed[i].geometry != geometry) {
      out.failed = static_cast<int>(i);
      out.off_object = true;
      return out;
    }
  const grasp::ContactQuality q = grasp::QualityWhereLanded(landed, center_of_mass, hold);
  out.epsilon = q.hull.epsilon;
  out.ssm = q.ssm;
  if (!q.force_closure) out.failed = MostTurnedFinger(landed, planned_normals);
  return out;
}

/// The verification as it goes: the checks' shared landing parameters and tallies.
struct Verifying {
  const PlanningScene& scene;
  const GraspToVerify& grasp;
  grasp::LandingParams landing;
  grasp::HoldParams hold;
  GraspVerification v;
  std::vector<grasp::FingertipLanding> landed;  ///< On the planned scene (the fine sweep).
  json sweep = json::array();
  double closure_epsilon{-1}, worst_epsilon{-1};
  int perturbations_closed{0}, alternatives_closed{0};
  /// A landing that closes is counted in `closed`; one that does not records its failing finger
  /// and returns true.
  bool Refused(const LandedClosure& c, int& closed) {
    if (c.epsilon >= 0) worst_epsilon = std::min(worst_epsilon, c.epsilon);
    if (c.failed < 0) {
      ++closed;
      return false;
    }
    v.failing.push_back(c.failed);
    return true;
  }
};

Verifying Start(const PlanningScene& scene, const GraspToVerify& g) {
  Verifying s{scene, g, {}, {}, {}, {}};
  const RunParams& p = scene.params;
  s.landing.radius = p.fingertip.radius;
  s.landing.approach_distance = p.fingertip.approach_distance;
  s.hold.mu = g.problem.mu;
  s.hold.cone_edges = g.problem.cone_edges;
  s.hold.min_epsilon = std::max(p.planner.min_epsilon, p.min_landed_epsilon);
  s.hold.torque_scale = g.torque_scale;
  s.hold.gravity = g.problem.gravity;
  return s;
}

/// Why a finger failed the fine sweep, for the reason.
std::string SweepFailure(const grasp::FingertipLanding& f, int geometry, bool ok, bool grazes_self,
                         double clearance) {
  const std::string clearance_mm = std::to_string(static_cast<int>(std::lround(1e3 * clearance)));
  return ok && grazes_self ? " passes closer than " + clearance_mm +
                                 " mm to its own object before its contact"
         : ok ? " passes closer than " + clearance_mm + " mm to another product"
         : f.outcome == grasp::Landing::kTouched && f.geometry != geometry
             ? " meets another product before its contact"
         : f.outcome == grasp::Landing::kBlockedByBelt ? " meets the belt or a rail"
         : f.outcome == grasp::Landing::kStartsInside  ? " starts inside a solid"
         : f.outcome == grasp::Landing::kPathBlocked   ? " has its path above blocked"
         : f.outcome == grasp::Landing::kMissed        ? " does not reach its contact"
                                                       : " lands off its contact";
}

/// The fine sweep, and the same with the fingertip grown by the clearance it keeps from other
/// products (poses are estimates): its own object may now come a clearance early, nothing else
/// may come first.
void CheckSweep(Verifying& s) {
  const GraspToVerify& g = s.grasp;
  const grasp::FingertipParams& fingertip = s.scene.params.fingertip;
  s.landed = grasp::LandFingertips(s.scene.access, g.contacts, g.approach, s.landing);
  grasp::LandingParams wide = s.landing;
  wide.radius += fingertip.neighbour_clearance;
  const auto grown = grasp::LandFingertips(s.scene.access, g.contacts, g.approach, wide);
  for (size_t i = 0; i < s.landed.size(); ++i) {
    const grasp::FingertipLanding& f = s.landed[i];
    const bool on_object = f.outcome == grasp::Landing::kTouched && f.geometry == g.geometry;
    // A model-free product's box stays inside its visible points: the fingertip may pass the
    // planned point onto it or miss it, but nothing else may come first.
    const bool ok = g.model_free ? (on_object && f.shortfall <= kLandingTolerance) ||
                                       f.outcome == grasp::Landing::kMissed
                                 : on_object && std::abs(f.shortfall) <= kLandingTolerance;
    const grasp::FingertipLanding& w = grown[i];
    // (The belt is where the plane says: belt_clearance keeps the fingertip off it.) Grown, the
    // fingertip's planned centre moved out by the clearance too, so on its own object it should
    // touch where it was planned to: touching it much earlier, it grazes another part of it (an
    // arm of an outline, a rib) on the way, which a pose error makes a collision.
    const bool grazes_self = !g.model_free && w.outcome == grasp::Landing::kTouched &&
                             w.geometry == g.geometry && w.shortfall > kLandingTolerance;
    const bool clear =
        w.outcome == grasp::Landing::kMissed || w.outcome == grasp::Landing::kBlockedByBelt ||
        (w.outcome == grasp::Landing::kTouched && w.geometry == g.geometry && !grazes_self);
    s.sweep.push_back({{"outcome", grasp::ToString(f.outcome)},
                       {"shortfall_mm", 1e3 * f.shortfall},
                       {"clearance_ok", clear}});
    if (ok && clear) continue;
    s.v.failing.push_back(static_cast<int>(i));
    if (!s.v.reason.empty()) continue;
    s.v.reason = "finger " + std::to_string(i) +
                 SweepFailure(f, g.geometry, ok, grazes_self, fingertip.neighbour_clearance) +
                 " (fine sweep)";
  }
}

/// Where the fingertips land on the planned scene, the grasp must still close, by a margin
/// (RunParams::min_landed_epsilon): a sample on an edge meets the mean of the faces' normals
/// there, not its own (a model's landing only: a model-free product's box is not its surface).
void CheckLandedClosure(Verifying& s) {
  const GraspToVerify& g = s.grasp;
  if (!s.v.failing.empty() || g.model_free) return;  // every finger landed on its object
  const LandedClosure c = ClosureWhereLanded(s.landed, g.geometry, g.contacts.normals,
                                             g.problem.center_of_mass, s.hold);
  s.closure_epsilon = c.epsilon;
  if (c.failed >= 0) {
    s.v.failing.push_back(c.failed);  // the contact whose normal turned most
    s.v.reason = "not force closed where the fingertips land on the planned scene (finger " +
                 std::to_string(c.failed) + "'s normal turns most)";
  } else if (c.ssm <= 0) {  // the evaluation at the truth asks the same (grasp::HoldCheck)
    s.v.failing.push_back(MostTurnedFinger(s.landed, g.contacts.normals));
    char buf[160];
    std::snprintf(buf, sizeof buf,
                  "the centre of mass is outside the support polygon where the fingertips land "
                  "on the planned scene (SSM %.2f mm)",
                  1e3 * c.ssm);
    s.v.reason = buf;
  }
}

/// The same under the pose's error: moving the fingertips by a small motion about the object's
/// centre is moving the object by its inverse. Each must land on the object and close there
/// (the neighbours' margin is the grown sweep's).
void CheckPerturbations(Verifying& s) {
  const GraspToVerify& g = s.grasp;
  const RunParams& p = s.scene.params;
  if (!s.v.failing.empty() || g.model_free || p.pose_perturbations <= 0) return;
  std::mt19937_64 rng(p.seed * 1000003ULL + static_cast<uint64_t>(g.geometry));
  std::normal_distribution<double> gauss;
  const Eigen::Vector3d centre = g.problem.center_of_mass;
  const auto random_unit = [&] {
    Eigen::Vector3d u;
    do u = {gauss(rng), gauss(rng), gauss(rng)};
    while (u.norm() < 1e-6);
    return Eigen::Vector3d(u.normalized());
  };
  for (int k = 0; k < p.pose_perturbations; ++k) {
    const Eigen::Matrix3d R =
        Eigen::AngleAxisd(p.perturbation_deg * std::numbers::pi / 180, random_unit())
            .toRotationMatrix();
    const Eigen::Vector3d shift = 1e-3 * p.perturbation_mm * random_unit();
    core::SurfaceNodes moved;
    moved.positions = (R * (g.contacts.positions.colwise() - centre)).colwise() + (centre + shift);
    moved.normals = R * g.contacts.normals;
    const core::Points3 moved_path = R * g.approach;
    const LandedClosure c = ClosureWhereLanded(
        grasp::LandFingertips(s.scene.access, moved, moved_path, s.landing), g.geometry,
        moved.normals, g.problem.center_of_mass, s.hold);
    if (!s.Refused(c, s.perturbations_closed)) continue;
    const std::string why = c.off_object
                                ? " does not land on its object"
                                : "'s normal turns most, and the grasp is not force closed,";
    char motion[96];
    std::snprintf(motion, sizeof motion, " with the object turned %.1f deg and shifted %.2f mm",
                  p.perturbation_deg, p.perturbation_mm);
    s.v.reason = "finger " + std::to_string(c.failed) + why + motion + " (pose error " +
                 std::to_string(k + 1) + " of " + std::to_string(p.pose_perturbations) + ")";
    break;
  }
}

/// The paths against the measured depth, where matter no model explains blocks them.
grasp::DepthClearance CheckDepth(Verifying& s) {
  const PlanningScene& scene = s.scene;
  const grasp::DepthClearance depth = grasp::CheckDepthClearance(
      scene.view.depth, scene.view.camera, scene.X_CK, *scene.depth_scene, s.grasp.contacts,
      s.grasp.approach, scene.params.fingertip);
  for (size_t i = 0; i < depth.blocked_samples.size(); ++i) {
    if (depth.blocked_samples[i] < depth.min_samples) continue;
    if (std::find(s.v.failing.begin(), s.v.failing.end(), static_cast<int>(i)) ==
        s.v.failing.end())
      s.v.failing.push_back(static_cast<int>(i));
    if (s.v.reason.empty())
      s.v.reason = "finger " + std::to_string(i) + "'s path meets measured points no model " +
                   "explains (" + std::to_string(depth.blocked_samples[i]) + " samples)";
  }
  return depth;
}

/// The approach paths of two fingers must not cross (the planner's hand limits hold it already).
void CheckCrossing(Verifying& s) {
  const core::SurfaceNodes& c = s.grasp.contacts;
  const core::Points3& a_C = s.grasp.approach;
  for (Eigen::Index a = 0; a < c.positions.cols() && s.v.failing.empty(); ++a)
    for (Eigen::Index b = a + 1; b < c.positions.cols(); ++b)
      if (!grasp::ApproachPathsClear(c.positions.col(a), c.normals.col(a), a_C.col(a),
                                     c.positions.col(b), c.normals.col(b), a_C.col(b),
                                     s.scene.params.fingertip)) {
        s.v.failing = {static_cast<int>(a), static_cast<int>(b)};
        s.v.reason = "the approach paths of fingers " + std::to_string(a) + " and " +
                     std::to_string(b) + " cross";
        break;
      }
}

/// Last, the registration's alternatives: poses of the same model that explain the depth about
/// as well as the estimate (a blob upside down). The fingertips, where they are, should land on
/// the product lying that way and close there too; a grasp that does not is replanned, and kept
/// when no replan closes in all (PlanObject: it still holds on the estimate).
void CheckAlternatives(Verifying& s, const AlternativePoses& alternatives) {
  const GraspToVerify& g = s.grasp;
  for (size_t k = 0; k < alternatives.size() && s.v.failing.empty() && !g.model_free; ++k) {
    const AlternativePose& alt = *alternatives[k];
    const LandedClosure c =
        ClosureWhereLanded(grasp::LandFingertips(alt.access, g.contacts, g.approach, s.landing),
                           alt.geometry, g.contacts.normals, alt.center_of_mass_C, s.hold);
    if (!s.Refused(c, s.alternatives_closed)) continue;
    const std::string why = c.off_object
                                ? " does not land on it"
                                : "'s normal turns most, and the grasp is not force closed there";
    s.v.alternatives_only = true;
    char turn[48];
    std::snprintf(turn, sizeof turn, "%.0f deg", alt.turn_deg);
    s.v.reason = "with the product in the registration's alternative pose " +
                 std::to_string(k + 1) + " (" + turn + " from the estimate), finger " +
                 std::to_string(c.failed) + why;
  }
}

json Report(const Verifying& s, const grasp::DepthClearance& depth, size_t alternatives) {
  return {{"sweep", s.sweep},
          {"epsilon_landed", s.closure_epsilon >= 0 ? json(s.closure_epsilon) : json(nullptr)},
          {"pose_perturbations", s.scene.params.pose_perturbations},
          {"perturbations_closed", s.perturbations_closed},
          {"epsilon_landed_worst", s.worst_epsilon >= 0 ? json(s.worst_epsilon) : json(nullptr)},
          {"pose_alternatives", alternatives},
          {"alternatives_closed", s.alternatives_closed},
          {"depth_blocked_samples", depth.blocked_samples},
          {"depth_samples", depth.samples},
          {"depth_pixels_rendered", depth.pixels_rendered}};
}

}  // namespace

grasp::FootprintParams FootprintFor(const RunParams& p) {
  grasp::FootprintParams f;
  f.fingertip_radius = p.crease_check ? p.fingertip.radius : 0;
  return f;
}

GraspVerification VerifyGrasp(const PlanningScene& scene, const GraspToVerify& grasp,
                              const AlternativePoses& alternatives) {
  Verifying s = Start(scene, grasp);
  CheckSweep(s);
  CheckLandedClosure(s);
  s.worst_epsilon = s.closure_epsilon;
  CheckPerturbations(s);
  const grasp::DepthClearance depth = CheckDepth(s);
  CheckCrossing(s);
  CheckAlternatives(s, alternatives);
  s.v.report = Report(s, depth, alternatives.size());
  return s.v;
}

}  // namespace stablegrasp::pipeline
