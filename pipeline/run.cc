#include "pipeline/run.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <numbers>
#include <random>
#include <sstream>
#include <tuple>

#include "geometry/primitives.h"
#include "core/error.h"
#include "core/process.h"
#include "datasets/bop.h"
#include "datasets/json_io.h"
#include "geometry/mass_properties.h"
#include "simulation/products.h"
#include "geometry/raycaster.h"
#include "grasp/depth_clearance.h"
#include "grasp/footprint.h"
#include "grasp/landing.h"
#include "perception/cell_calibration.h"
#include "pipeline/batch.h"
#include "pipeline/calibration_io.h"
#include "pipeline/cell_frame.h"
#include "pipeline/figures.h"
#include "pipeline/grasp_eval.h"
#include "pipeline/grasp_json.h"
#include "pipeline/segment.h"

namespace stablegrasp::pipeline {
namespace {

namespace fs = std::filesystem;
using core::Clock;
using nlohmann::json;
constexpr auto Ms = core::MillisecondsSince;

constexpr auto Vec = datasets::VectorToJson;

/// Per model, what planning needs besides the library's surface samples.
struct PlanningModel {
  Eigen::Vector3d center_of_mass_O{Eigen::Vector3d::Zero()};
  double mass{0};              ///< kg
  core::Points3 error_points;  ///< Vertices for pose errors.
  grasp::Footprint footprint;  ///< Of the library's surface samples, object frame.
};

core::Pose Translation(const Eigen::Vector3d& t) {
  core::Pose X = core::Pose::Identity();
  X.translation() = t;
  return X;
}

/// Contacts of a grasp in one frame: positions, outward normals and approach directions (the
/// direction the fingertip moves in onto the contact: minus its free path, the normal or tilted
/// up from it).
json ContactsInFrame(const core::Pose& X_FC, const core::Points3& positions_C,
                     const core::Points3& normals_C, const core::Points3& paths_C) {
  json out = json::array();
  for (Eigen::Index i = 0; i < positions_C.cols(); ++i) {
    const Eigen::Vector3d n = X_FC.linear() * normals_C.col(i);
    out.push_back({{"position", Vec(X_FC * Eigen::Vector3d(positions_C.col(i)))},
                   {"normal", Vec(n)},
                   {"approach", Vec(-(X_FC.linear() * paths_C.col(i)))}});
  }
  return out;
}

struct ObjectContext {
  const datasets::SceneView* view{nullptr};
  const registration::LoadedModels* models{nullptr};
  const registration::ModelLibrary* library{nullptr};
  const std::vector<PlanningModel>* planning{nullptr};
  const RunParams* params{nullptr};
  /// The scene the fingertips move in: the belt and the products still on it.
  grasp::AccessScene access;
  /// Every product as registered, picked or not: what explains the measured depth.
  const geometry::Raycaster* depth_scene{nullptr};
  /// The belt's meshes (surface and rails) at support_pose, for scenes of one product.
  const std::vector<core::TriangleMesh>* support{nullptr};
  core::Pose support_pose{core::Pose::Identity()};
  core::Pose X_CK{core::Pose::Identity()};
  core::Pose X_RC{core::Pose::Identity()};
  /// Per localized object, the ground-truth index it is paired with for its pose error (-1: none).
  const std::vector<int>* truth_match{nullptr};
  /// The image's ground truth, read apart from the scan; only the pose errors and the grasp
  /// evaluation use it (true_scene: null without ground truth).
  const std::vector<datasets::GroundTruth>* truth{nullptr};
  const TrueGraspScene* true_scene{nullptr};
};

constexpr int kMaxAlternatives = 2;

struct GraspVerification {
  std::vector<int> failing;       ///< Fingers that failed; empty when verified.
  bool alternatives_only{false};  ///< Every check passed but an alternative pose's.
  std::string reason;
  json report;
};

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

/// The footprint's parameters for this run's fingertip.
grasp::FootprintParams FootprintFor(const RunParams& p) {
  grasp::FootprintParams f;
  f.fingertip_radius = p.crease_check ? p.fingertip.radius : 0;
  return f;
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

/// The product at one of the registration's alternative poses (PriorRegistration::alternatives)
/// alone on the belt: where the fingertips would land were it lying that way.
struct AlternativePose {
  geometry::Raycaster caster;
  grasp::AccessScene access;
  int geometry{-1};
  Eigen::Vector3d center_of_mass_C{Eigen::Vector3d::Zero()};
  double turn_deg{0};  ///< From the estimate.
};

/// What the planner did not use, for the chosen contacts: the fine sweep of each fingertip onto
/// the scene it planned in (grasp::LandFingertips; accessibility's capsule rays only sample it),
/// which must arrive at the contact on its own object first; and the paths against the measured
/// depth (grasp::CheckDepthClearance), where matter that no model explains blocks them. The
/// approach paths of two fingers must not cross (the planner's hand limits hold it already).
GraspVerification VerifyGrasp(const ObjectContext& ctx, int geometry, bool model_free,
                              const core::SurfaceNodes& contacts, const core::Points3& approach,
                              const grasp::FingertipParams& fingertip,
                              const grasp::GraspProblem& problem, double torque_scale,
                              double min_epsilon,
                              const std::vector<std::unique_ptr<AlternativePose>>& alternatives) {
  GraspVerification v;
  constexpr double kLandingTolerance = 0.001;  // m, from the planned contact along the approach
  grasp::LandingParams lp;
  lp.radius = fingertip.radius;
  lp.approach_distance = fingertip.approach_distance;
  const auto landed = grasp::LandFingertips(ctx.access, contacts, approach, lp);
  // The same with the fingertip grown by the clearance it keeps from other products (poses are
  // estimates): its own object may now come a clearance early, nothing else may come first.
  grasp::LandingParams wide = lp;
  wide.radius += fingertip.neighbour_clearance;
  const auto grown = grasp::LandFingertips(ctx.access, contacts, approach, wide);
  json sweep = json::array();
  for (size_t i = 0; i < landed.size(); ++i) {
    const grasp::FingertipLanding& f = landed[i];
    const bool on_object = f.outcome == grasp::Landing::kTouched && f.geometry == geometry;
    // A model-free product's box stays inside its visible points: the fingertip may pass the
    // planned point onto it or miss it, but nothing else may come first.
    const bool ok = model_free ? (on_object && f.shortfall <= kLandingTolerance) ||
                                     f.outcome == grasp::Landing::kMissed
                               : on_object && std::abs(f.shortfall) <= kLandingTolerance;
    const grasp::FingertipLanding& g = grown[i];
    // (The belt is where the plane says: belt_clearance keeps the fingertip off it.) Grown, the
    // fingertip's planned centre moved out by the clearance too, so on its own object it should
    // touch where it was planned to: touching it much earlier, it grazes another part of it (an
    // arm of an outline, a rib) on the way, which a pose error makes a collision.
    const bool grazes_self = !model_free && g.outcome == grasp::Landing::kTouched &&
                             g.geometry == geometry && g.shortfall > kLandingTolerance;
    const bool clear =
        g.outcome == grasp::Landing::kMissed || g.outcome == grasp::Landing::kBlockedByBelt ||
        (g.outcome == grasp::Landing::kTouched && g.geometry == geometry && !grazes_self);
    sweep.push_back({{"outcome", grasp::ToString(f.outcome)},
                     {"shortfall_mm", 1e3 * f.shortfall},
                     {"clearance_ok", clear}});
    if (ok && clear) continue;
    v.failing.push_back(static_cast<int>(i));
    if (!v.reason.empty()) continue;
    const std::string clearance_mm =
        std::to_string(static_cast<int>(std::lround(1e3 * fingertip.neighbour_clearance)));
    v.reason = "finger " + std::to_string(i) +
               (ok && grazes_self ? " passes closer than " + clearance_mm +
                                        " mm to its own object before its contact"
                : ok ? " passes closer than " + clearance_mm + " mm to another product"
                : f.outcome == grasp::Landing::kTouched && f.geometry != geometry
                    ? " meets another product before its contact"
                : f.outcome == grasp::Landing::kBlockedByBelt ? " meets the belt or a rail"
                : f.outcome == grasp::Landing::kStartsInside  ? " starts inside a solid"
                : f.outcome == grasp::Landing::kPathBlocked   ? " has its path above blocked"
                : f.outcome == grasp::Landing::kMissed        ? " does not reach its contact"
                                                              : " lands off its contact") +
               " (fine sweep)";
  }
  // Where the fingertips land on the planned scene, the grasp must still close, by a margin
  // (RunParams::min_landed_epsilon): a sample on an edge meets the mean of the faces' normals
  // there, not its own (a model's landing only: a model-free product's box is not its surface).
  double closure_epsilon = -1;
  grasp::HoldParams hold_params;
  hold_params.mu = problem.mu;
  hold_params.cone_edges = problem.cone_edges;
  hold_params.min_epsilon = std::max(min_epsilon, ctx.params->min_landed_epsilon);
  hold_params.torque_scale = torque_scale;
  hold_params.gravity = problem.gravity;
  if (v.failing.empty() && !model_free) {  // every finger landed on its object (the sweep)
    const LandedClosure c =
        ClosureWhereLanded(landed, geometry, contacts.normals, problem.center_of_mass, hold_params);
    closure_epsilon = c.epsilon;
    if (c.failed >= 0) {
      v.failing.push_back(c.failed);  // the contact whose normal turned most
      v.reason = "not force closed where the fingertips land on the planned scene (finger " +
                 std::to_string(c.failed) + "'s normal turns most)";
    } else if (c.ssm <= 0) {  // the evaluation at the truth asks the same (grasp::HoldCheck)
      v.failing.push_back(MostTurnedFinger(landed, contacts.normals));
      char buf[160];
      std::snprintf(buf, sizeof buf,
                    "the centre of mass is outside the support polygon where the fingertips land "
                    "on the planned scene (SSM %.2f mm)",
                    1e3 * c.ssm);
      v.reason = buf;
    }
  }
  // The pose perturbations and the alternative poses below: a landing that closes is counted,
  // one that does not records its failing finger (true).
  double worst_epsilon = closure_epsilon;
  auto refused = [&](const LandedClosure& c, int& closed) {
    if (c.epsilon >= 0) worst_epsilon = std::min(worst_epsilon, c.epsilon);
    if (c.failed < 0) {
      ++closed;
      return false;
    }
    v.failing.push_back(c.failed);
    return true;
  };
  // The same under the pose's error: moving the fingertips by a small motion about the object's
  // centre is moving the object by its inverse. Each must land on the object and close there
  // (the neighbours' margin is the grown sweep's above).
  const RunParams& p = *ctx.params;
  int perturbations_closed = 0;
  if (v.failing.empty() && !model_free && p.pose_perturbations > 0) {
    std::mt19937_64 rng(p.seed * 1000003ULL + static_cast<uint64_t>(geometry));
    std::normal_distribution<double> gauss;
    const Eigen::Vector3d centre = problem.center_of_mass;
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
      moved.positions = (R * (contacts.positions.colwise() - centre)).colwise() + (centre + shift);
      moved.normals = R * contacts.normals;
      const core::Points3 moved_path = R * approach;
      const LandedClosure c =
          ClosureWhereLanded(grasp::LandFingertips(ctx.access, moved, moved_path, lp), geometry,
                             moved.normals, problem.center_of_mass, hold_params);
      if (!refused(c, perturbations_closed)) continue;
      const std::string why = c.off_object
                                  ? " does not land on its object"
                                  : "'s normal turns most, and the grasp is not force closed,";
      char motion[96];
      std::snprintf(motion, sizeof motion, " with the object turned %.1f deg and shifted %.2f mm",
                    p.perturbation_deg, p.perturbation_mm);
      v.reason = "finger " + std::to_string(c.failed) + why + motion + " (pose error " +
                 std::to_string(k + 1) + " of " + std::to_string(p.pose_perturbations) + ")";
      break;
    }
  }
  const grasp::DepthClearance depth = grasp::CheckDepthClearance(
      ctx.view->depth, ctx.view->camera, ctx.X_CK, *ctx.depth_scene, contacts, approach, fingertip);
  for (size_t i = 0; i < depth.blocked_samples.size(); ++i) {
    if (depth.blocked_samples[i] < depth.min_samples) continue;
    if (std::find(v.failing.begin(), v.failing.end(), static_cast<int>(i)) == v.failing.end())
      v.failing.push_back(static_cast<int>(i));
    if (v.reason.empty())
      v.reason = "finger " + std::to_string(i) + "'s path meets measured points no model " +
                 "explains (" + std::to_string(depth.blocked_samples[i]) + " samples)";
  }
  for (Eigen::Index a = 0; a < contacts.positions.cols() && v.failing.empty(); ++a)
    for (Eigen::Index b = a + 1; b < contacts.positions.cols(); ++b)
      if (!grasp::ApproachPathsClear(contacts.positions.col(a), contacts.normals.col(a),
                                     approach.col(a), contacts.positions.col(b),
                                     contacts.normals.col(b), approach.col(b), fingertip)) {
        v.failing = {static_cast<int>(a), static_cast<int>(b)};
        v.reason = "the approach paths of fingers " + std::to_string(a) + " and " +
                   std::to_string(b) + " cross";
        break;
      }
  // Last, the registration's alternatives: poses of the same model that explain the depth about
  // as well as the estimate (a blob upside down). The fingertips, where they are, should land on
  // the product lying that way and close there too; a grasp that does not is replanned, and kept
  // when no replan closes in all (GraspObject: it still holds on the estimate).
  int alternatives_closed = 0;
  for (size_t k = 0; k < alternatives.size() && v.failing.empty() && !model_free; ++k) {
    const AlternativePose& alt = *alternatives[k];
    const LandedClosure c =
        ClosureWhereLanded(grasp::LandFingertips(alt.access, contacts, approach, lp), alt.geometry,
                           contacts.normals, alt.center_of_mass_C, hold_params);
    if (!refused(c, alternatives_closed)) continue;
    const std::string why = c.off_object
                                ? " does not land on it"
                                : "'s normal turns most, and the grasp is not force closed there";
    v.alternatives_only = true;
    char turn[48];
    std::snprintf(turn, sizeof turn, "%.0f deg", alt.turn_deg);
    v.reason = "with the product in the registration's alternative pose " + std::to_string(k + 1) +
               " (" + turn + " from the estimate), finger " + std::to_string(c.failed) + why;
  }
  v.report = {{"sweep", sweep},
              {"epsilon_landed", closure_epsilon >= 0 ? json(closure_epsilon) : json(nullptr)},
              {"pose_perturbations", p.pose_perturbations},
              {"perturbations_closed", perturbations_closed},
              {"epsilon_landed_worst", worst_epsilon >= 0 ? json(worst_epsilon) : json(nullptr)},
              {"pose_alternatives", alternatives.size()},
              {"alternatives_closed", alternatives_closed},
              {"depth_blocked_samples", depth.blocked_samples},
              {"depth_samples", depth.samples},
              {"depth_pixels_rendered", depth.pixels_rendered}};
  return v;
}

/// Per localized object, the ground-truth object its pose error is measured against: estimates
/// and true objects of the same model within half its diameter, paired one to one, nearest first
/// (as `evaluate` pairs them); -1 for none. Evaluation only.
std::vector<int> PairWithTruth(const SceneLocalization& loc,
                               const registration::ModelLibrary& library,
                               const std::vector<datasets::GroundTruth>& truth,
                               const core::Pose& X_CK) {
  std::vector<std::tuple<double, size_t, size_t>> pairs;
  for (size_t o = 0; o < loc.objects.size(); ++o) {
    const registration::PriorRegistration& r = loc.objects[o].registration;
    if (!r.found) continue;
    const registration::LibraryModel& m = library.model(r.model);
    for (size_t g = 0; g < truth.size(); ++g) {
      if (truth[g].obj_id != m.obj_id) continue;
      const core::Pose X = truth[g].X_CO ? *truth[g].X_CO : X_CK * truth[g].X_KO;
      const double d = (X.translation() - r.X_CO.translation()).norm();
      if (d < 0.5 * m.diameter) pairs.emplace_back(d, o, g);
    }
  }
  return PairNearestFirst(std::move(pairs), loc.objects.size(), truth.size());
}

/// Plans, verifies and reports one object. `geometry` is its id in the access scene.
json GraspObject(const ObjectContext& ctx, const LocalizedObject& object,
                 const perception::Cloud* cluster, int geometry, const std::string& figure_path,
                 ObjectOutcome& outcome, std::vector<OverlayObject>& overlay) {
  const RunParams& p = *ctx.params;
  const registration::PriorRegistration& r = object.registration;
  json j = LocalizedObjectToJson(object, *ctx.library, ctx.X_CK);
  const auto start = Clock::now();
  grasp::GraspProblem problem;
  // Planned with conservative cones, so that small pose errors keep the grasp closed.
  problem.mu = p.mu * p.friction_margin;
  problem.fingers = p.fingers;
  problem.gravity = {0, 0, -1};  // -z of the cell
  problem.hand.min_spacing = std::max(problem.hand.min_spacing, 2 * p.fingertip.radius);
  problem.hand.fingertip_radius = p.fingertip.radius;
  problem.hand.approach_distance = p.fingertip.approach_distance;
  core::SurfaceNodes nodes_C;
  std::vector<double> node_mu;  // per node of nodes_C; empty: problem.mu everywhere
  std::vector<bool> crease;     // per node of nodes_C: left out (Footprint::crease); empty: none
  if (r.found) {
    const registration::LibraryModel& m = ctx.library->model(r.model);
    const PlanningModel& pm = (*ctx.planning)[static_cast<size_t>(r.model)];
    nodes_C.positions = r.X_CO * m.samples.positions;
    // Each node's cone kept against how far the normal its fingertip meets may turn under the
    // pose's error (grasp::Footprint: wide on and near edges and ribs); full cones without.
    nodes_C.normals = r.X_CO.linear() * m.samples.normals;
    if (p.footprint) node_mu = grasp::FootprintFriction(pm.footprint, problem.mu);
    if (p.footprint && p.crease_check) crease = pm.footprint.crease;
    problem.center_of_mass = r.X_CO * pm.center_of_mass_O;
    problem.mass = pm.mass;
    outcome.model = m.name;
    outcome.registered = true;
    j["model_free"] = false;
    j["center_of_mass_source"] = "CAD model";
  } else if (cluster != nullptr && object.parts == 1 && cluster->size() >= p.fingers) {
    // Model-free: the visible points with their normals; the centre of mass under the visible
    // top, half way down to the belt.
    nodes_C.positions = cluster->points;
    nodes_C.normals = cluster->normals.cols() == cluster->size()
                          ? cluster->normals
                          : perception::EstimateNormals(cluster->points, ctx.X_CK.translation());
    if (p.footprint) {
      const grasp::Footprint fp = grasp::ComputeFootprint(nodes_C, FootprintFor(p));
      node_mu = grasp::FootprintFriction(fp, problem.mu);
    }
    const Eigen::Vector3d mean = cluster->points.rowwise().mean();
    problem.center_of_mass = {mean.x(), mean.y(),
                              ctx.access.belt_height + 0.5 * (mean.z() - ctx.access.belt_height)};
    outcome.model = "model-free";
    outcome.model_free = true;
    j["model_free"] = true;
    j["center_of_mass_source"] = "visible points (half way from their mean height to the belt)";
  } else {
    outcome.model = "unknown";
    outcome.reason = object.parts > 1
                         ? "part of a touching cluster that no model explains: not planned"
                         : "too few points to plan on";
    j["model_free"] = false;
    j["grasped"] = false;
    j["grasp"] = nullptr;
    j["grasp_reason"] = outcome.reason;
    outcome.time_ms = object.time_ms + Ms(start);
    j["timings_ms"] = {{"register", object.time_ms}, {"total", outcome.time_ms}};
    return j;
  }
  j["center_of_mass_C"] = Vec(problem.center_of_mass);
  outcome.nodes = static_cast<int>(nodes_C.positions.cols());

  // Accessibility of every node, then the planner over the reachable ones only.
  const grasp::Accessibility access =
      grasp::ComputeAccessibility(ctx.access, geometry, nodes_C, p.fingertip, outcome.model_free);
  outcome.accessible = access.reachable();
  json counts;
  for (int c = 0; c < grasp::kAccessClasses; ++c)
    counts[grasp::ToString(static_cast<grasp::Access>(c))] = access.counts[static_cast<size_t>(c)];
  j["accessibility"] = {{"nodes", nodes_C.positions.cols()},
                        {"reachable", access.reachable()},
                        {"counts", counts},
                        {"fingertip_radius", p.fingertip.radius},
                        {"approach_distance", p.fingertip.approach_distance},
                        {"time_ms", access.time_ms}};
  // The reachable nodes, but not those in a concave crease (a model's clean samples only: on a
  // cluster's measured normals a crease is as often noise, and there the cone is narrowed).
  std::vector<int> reachable;
  int in_crease = 0;
  for (const int i : access.ReachableNodes())
    if (!crease.empty() && crease[static_cast<size_t>(i)])
      ++in_crease;
    else
      reachable.push_back(i);
  j["accessibility"]["reachable_in_crease"] = in_crease;
  json timings = {{"register", object.time_ms}, {"accessibility", access.time_ms}};
  if (static_cast<int>(reachable.size()) < p.fingers) {
    outcome.reason = "only " + std::to_string(reachable.size()) + " of " +
                     std::to_string(nodes_C.positions.cols()) +
                     " nodes are reachable by a fingertip" +
                     (in_crease > 0 ? " outside a concave crease" : "");
    j["grasped"] = false;
    j["grasp"] = nullptr;
    j["grasp_reason"] = outcome.reason;
    j["timings_ms"] = timings;
    outcome.time_ms = object.time_ms + Ms(start);
    return j;
  }
  // Plan, then verify what the planner did not use; a contact that fails takes the nodes within
  // a fingertip's width of it out, and the planner goes again (RunParams::max_replans times at most).
  std::vector<int> usable = reachable;
  grasp::PlanResult plan;
  std::vector<int> chosen;
  core::SurfaceNodes contacts;
  core::Points3 approach;
  std::vector<int> object_nodes;  // the contacts' indices among all the posed object's nodes
  std::string verify_reason;
  json rejected = json::array();
  double plan_ms = 0, verify_ms = 0;
  int replans = 0;
  json verification;
  // The registration's alternative poses (at most kMaxAlternatives), each in a scene of its own.
  std::vector<std::unique_ptr<AlternativePose>> alternatives;
  if (r.found && p.check_alternatives && ctx.support != nullptr) {
    const auto& mesh = (*ctx.models).prepared[static_cast<size_t>(r.model)].model.mesh;
    const PlanningModel& pm = (*ctx.planning)[static_cast<size_t>(r.model)];
    for (const core::Pose& X : r.alternatives) {
      if (static_cast<int>(alternatives.size()) == kMaxAlternatives) break;
      auto alt = std::make_unique<AlternativePose>();
      for (const auto& belt : *ctx.support)
        alt->access.belt_geometries.push_back(alt->caster.Add(belt, ctx.support_pose));
      alt->geometry = alt->caster.Add(mesh, X);
      alt->caster.Commit();
      alt->access.scene = &alt->caster;
      alt->access.belt_height = ctx.access.belt_height;
      alt->center_of_mass_C = X * pm.center_of_mass_O;
      alt->turn_deg = Eigen::AngleAxisd(X.linear().transpose() * r.X_CO.linear()).angle() * 180 /
                      std::numbers::pi;
      alternatives.push_back(std::move(alt));
    }
  }
  // The planner's nodes: the usable ones of the posed object's.
  auto set_problem_nodes = [&](const std::vector<int>& nodes) {
    problem.nodes.positions = nodes_C.positions(Eigen::all, nodes);
    problem.nodes.normals = nodes_C.normals(Eigen::all, nodes);
    problem.approach = access.approach(Eigen::all, nodes);
    problem.node_mu.clear();
    if (!node_mu.empty())
      for (const int i : nodes) problem.node_mu.push_back(node_mu[static_cast<size_t>(i)]);
  };
  // A grasp that passed every check but an alternative pose's, kept in case no replan passes all.
  struct Attempt {
    grasp::PlanResult plan;
    std::vector<int> chosen;
    core::SurfaceNodes contacts;
    core::Points3 approach;
    std::vector<int> object_nodes, usable;
    json verification;
    std::string reason;
  };
  std::optional<Attempt> fallback;
  for (int attempt = 0;; ++attempt) {
    verification = json::object();  // this attempt's checks only
    set_problem_nodes(usable);
    const auto plan_start = Clock::now();
    plan = grasp::PlanGrasp(problem, p.planner);
    plan_ms += Ms(plan_start);
    chosen = plan.best.nodes;
    contacts.positions = problem.nodes.positions(Eigen::all, chosen);
    contacts.normals = problem.nodes.normals(Eigen::all, chosen);
    approach = problem.approach(Eigen::all, chosen);
    object_nodes.clear();
    for (const int c : chosen) object_nodes.push_back(usable[static_cast<size_t>(c)]);
    verify_reason.clear();
    if (chosen.empty()) break;
    std::vector<int> failing;
    if (!plan.force_closure) {
      // Closed by the search's LP but not by the final 6-D check (marginal, or open): the same
      // turn-down as a failed verification, all its contacts' neighbourhoods out. Nothing closed
      // at all: planning again would find nothing either.
      if (!plan.best.closure || attempt == p.max_replans) break;
      rejected.push_back(plan.reason);
      for (int f = 0; f < static_cast<int>(chosen.size()); ++f) failing.push_back(f);
    } else if (!grasp::IsStable(plan)) {
      // Force closed, but no placement of the reachable nodes has the centre of mass inside the
      // fingertips' support polygon: not a stable grasp, and planning again on fewer nodes finds
      // no larger SSM.
      verify_reason = grasp::NoStableGraspReason(plan);
      rejected.push_back(verify_reason);
      break;
    } else {
      const auto verify_start = Clock::now();
      const GraspVerification v =
          VerifyGrasp(ctx, geometry, outcome.model_free, contacts, approach, p.fingertip, problem,
                      plan.torque_scale, p.planner.min_epsilon, alternatives);
      verify_ms += Ms(verify_start);
      verification = v.report;
      if (v.failing.empty()) break;
      if (v.alternatives_only && !fallback)
        fallback =
            Attempt{plan, chosen, contacts, approach, object_nodes, usable, verification, v.reason};
      verify_reason = v.reason;
      rejected.push_back(v.reason);
      if (attempt == p.max_replans) break;
      failing = v.failing;
    }
    ++replans;
    std::vector<int> keep;
    for (const int i : usable) {
      bool near = false;
      for (const int f : failing)
        near = near || (nodes_C.positions.col(i) - contacts.positions.col(f)).norm() <
                           2 * p.fingertip.radius;
      if (!near) keep.push_back(i);
    }
    usable = std::move(keep);
    if (static_cast<int>(usable.size()) < p.fingers) break;
  }
  if ((!plan.force_closure || !verify_reason.empty()) && fallback) {
    // No replan closed in every alternative pose: the first grasp that passed all else.
    plan = fallback->plan, chosen = fallback->chosen, contacts = fallback->contacts;
    approach = fallback->approach, object_nodes = fallback->object_nodes;
    set_problem_nodes(fallback->usable);
    verification = fallback->verification;
    verification["alternatives_failed"] = fallback->reason;
    verify_reason.clear();
  }
  verification["replans"] = replans;
  verification["rejected"] = rejected;
  j["grasp_verification"] = verification;
  timings["plan"] = plan_ms;
  timings["verify"] = verify_ms;
  json g = GraspToJson(problem, plan, p.planner);
  g["frame"] = "C";
  g["object_nodes"] = object_nodes;
  if (!problem.node_mu.empty()) {
    // The friction each contact's cone kept (the footprint's narrowing of planning_mu).
    json kept = json::array();
    for (const int c : chosen) kept.push_back(problem.node_mu[static_cast<size_t>(c)]);
    g["contact_mu"] = kept;
  }
  j["grasp"] = g;
  const core::Pose X_OC = r.found ? r.X_CO.inverse() : core::Pose::Identity();
  j["contacts"] = {
      {"C",
       ContactsInFrame(core::Pose::Identity(), contacts.positions, contacts.normals, approach)},
      {"R", ContactsInFrame(ctx.X_RC, contacts.positions, contacts.normals, approach)}};
  if (r.found)
    j["contacts"]["O"] = ContactsInFrame(X_OC, contacts.positions, contacts.normals, approach);
  // Quality with the full friction coefficient (closure at the planning one implies it).
  grasp::GraspProblem full_friction = problem;
  full_friction.mu = p.mu;
  full_friction.node_mu.clear();  // the nominal friction, as reported
  const grasp::ContactQuality quality =
      chosen.empty() ? grasp::ContactQuality{}
                     : grasp::EvaluateContacts(full_friction, chosen, p.planner.min_epsilon);
  j["ssm"] = plan.best.ssm;
  j["mu"] = p.mu;
  j["planning_mu"] = problem.mu;
  j["epsilon"] = quality.hull.epsilon;
  j["force_closure"] = plan.force_closure;
  outcome.ssm = plan.best.ssm;
  outcome.epsilon = quality.hull.epsilon;
  outcome.grasped = plan.force_closure && verify_reason.empty();
  if (!plan.force_closure)
    outcome.reason = plan.reason;
  else if (!verify_reason.empty())
    outcome.reason = verify_reason;
  j["grasped"] = outcome.grasped;
  if (!outcome.grasped) j["grasp_reason"] = outcome.reason;

  // Pose errors against the paired true object (PairWithTruth: as `evaluate` pairs them).
  const size_t index = static_cast<size_t>(outcome.index);  // of `object` in the localization
  const int paired = ctx.truth_match != nullptr && index < ctx.truth_match->size()
                         ? (*ctx.truth_match)[index]
                         : -1;
  if (r.found && paired >= 0) {
    const datasets::GroundTruth& gt = (*ctx.truth)[static_cast<size_t>(paired)];
    const core::Pose X_CO_true = gt.X_CO ? *gt.X_CO : ctx.X_CK * gt.X_KO;
    const PlanningModel& pm = (*ctx.planning)[static_cast<size_t>(r.model)];
    const auto& model = ctx.models->prepared[static_cast<size_t>(r.model)].model;
    const PoseErrors e = ComparePoses(pm.error_points, model.symmetry, r.X_CO, X_CO_true);
    outcome.rotation_error_deg = e.rotation_deg;
    outcome.translation_error_mm = e.translation_mm;
    j["pose_error"] = {{"rotation_deg", e.rotation_deg},
                       {"translation_mm", e.translation_mm},
                       {"mssd_mm", e.mssd_mm}};
  }
  // The grasp at the truth: its fingertips moved in along their approaches onto the true scene.
  double evaluation_ms = 0;
  if (ctx.true_scene != nullptr && static_cast<int>(chosen.size()) >= 3) {
    PlannedGrasp planned;
    planned.contacts_C = contacts;
    planned.free_path_C = approach;
    planned.ssm = plan.best.ssm;
    planned.grasped = outcome.grasped;
    planned.params.landing.radius = p.fingertip.radius;
    planned.params.landing.approach_distance = p.fingertip.approach_distance;
    planned.params.mu = problem.mu;
    planned.params.cone_edges = problem.cone_edges;
    planned.params.min_epsilon = p.planner.min_epsilon;
    planned.params.torque_scale = plan.torque_scale;
    planned.params.gravity = problem.gravity;
    // Evaluation, not inference: its own errors and its own time.
    const auto eval_start = Clock::now();
    try {
      outcome.at_truth = EvaluateGraspAtTruth(*ctx.true_scene, planned, p.min_ssm_share);
      j["at_truth"] = GraspAtTruthToJson(*outcome.at_truth, planned);
    } catch (const core::InputError& e) {
      j["at_truth_error"] = e.what();
    }
    evaluation_ms = Ms(eval_start);
    timings["evaluate_at_truth"] = evaluation_ms;
  }
  if (!figure_path.empty() && !chosen.empty()) {
    const auto fig_start = Clock::now();
    DrawTopView(problem, plan, figure_path);  // the paper's Fig. 5
    j["figure"] = fs::path(figure_path).filename().string();
    // Fig. 4 (3D) beside it, and Fig. 6 (the wrench space) for a closed grasp.
    const fs::path f(figure_path);
    auto beside = [&](const char* suffix) {
      return (f.parent_path() /
              (f.stem().string().substr(0, f.stem().string().rfind("_top")) + suffix))
          .string();
    };
    const std::string view3d = beside("_3d.png");
    Draw3DView(problem, plan, view3d);
    j["figure_3d"] = fs::path(view3d).filename().string();
    if (plan.force_closure) {
      const std::string wrench = beside("_wrench.png");
      DrawWrenchSpace(problem, plan, wrench);
      j["figure_wrench"] = fs::path(wrench).filename().string();
    }
    timings["figure"] = Ms(fig_start);
  }
  OverlayObject ov;
  ov.label = outcome.model;
  ov.center_C = problem.center_of_mass;
  ov.contacts_C = contacts.positions;
  ov.grasped = outcome.grasped;
  overlay.push_back(std::move(ov));
  outcome.time_ms = object.time_ms + Ms(start) - evaluation_ms;  // inference only
  timings["total"] = outcome.time_ms;
  j["timings_ms"] = timings;
  return j;
}

/// An object's outcome from its scene JSON (as GraspObject wrote it), for the summary.
ObjectOutcome OutcomeFromJson(const std::string& scene, int index, const json& o) {
  ObjectOutcome out;
  out.scene = scene;
  out.index = index;
  out.registered = o.value("found", false);
  out.model_free = o.value("model_free", false);
  out.model = out.registered   ? o.value("best_model", std::string("unknown"))
              : out.model_free ? std::string("model-free")
                               : std::string("unknown");
  out.grasped = o.value("grasped", false);
  out.ssm = datasets::NumberOr(o, "ssm", 0);
  out.epsilon = datasets::NumberOr(o, "epsilon", 0);
  if (o.contains("accessibility")) {
    out.nodes = datasets::IntOr(o.at("accessibility"), "nodes", 0);
    out.accessible = datasets::IntOr(o.at("accessibility"), "reachable", 0);
  }
  if (o.contains("timings_ms")) out.time_ms = datasets::NumberOr(o.at("timings_ms"), "total", 0);
  out.pick_pass = datasets::IntOr(o, "pick_pass", 0);
  if (o.contains("pose_error")) {
    out.rotation_error_deg = datasets::NumberOr(o.at("pose_error"), "rotation_deg", 0);
    out.translation_error_mm = datasets::NumberOr(o.at("pose_error"), "translation_mm", 0);
  }
  if (o.contains("at_truth")) out.at_truth = GraspAtTruthFromJson(o.at("at_truth"));
  out.reason = o.value("grasp_reason", std::string());
  return out;
}

}  // namespace

RunSummary RunPipeline(const RunParams& p, const BatchParams& batch_params) {
  const auto start = Clock::now();
  core::ThrowInputErrorUnless(!p.out_dir.empty(), "--out is required");
  core::ThrowInputErrorUnless(p.dataset_dir.empty() != p.scene_dir.empty(),
                              "give either --dataset or --scene");
  core::ThrowInputErrorUnless(p.fingers >= 3 && p.fingers <= 5, "--fingers must be 3, 4 or 5");
  datasets::BopImageList images;
  std::string models_dir = p.models_dir;
  if (!p.dataset_dir.empty()) {
    images = datasets::ListBopImages(p.dataset_dir, p.split, p.localize.targets);
    if (models_dir.empty()) models_dir = (fs::path(p.dataset_dir) / "models").string();
  } else {
    core::ThrowInputErrorUnless(fs::is_directory(p.scene_dir),
                                "scene folder '" + p.scene_dir + "' does not exist");
    images = datasets::ListSceneImages(p.scene_dir);
    if (models_dir.empty())
      models_dir = (fs::path(p.scene_dir).lexically_normal().parent_path().parent_path() / "models")
                       .string();
  }
  const registration::LoadedModels models = registration::LoadModels(models_dir);
  for (const std::string& w : models.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  const registration::ModelLibrary library(models.prepared, 0.0015, models.ids,
                                           p.localize.cache_dir);
  std::vector<PlanningModel> planning(models.prepared.size());
  for (size_t i = 0; i < models.prepared.size(); ++i) {
    const auto& mesh = models.prepared[i].model.mesh;
    planning[i].center_of_mass_O = models.prepared[i].center_of_mass;
    planning[i].mass = p.density * std::abs(geometry::ComputeMassProperties(mesh).volume);
    planning[i].error_points = PoseErrorPoints(mesh);
    if (p.footprint)
      planning[i].footprint =
          grasp::ComputeFootprint(library.model(static_cast<int>(i)).samples, FootprintFor(p));
  }
  std::map<int, TrueModel> true_models;  // for the evaluation at the truth
  for (size_t i = 0; i < models.prepared.size(); ++i)
    true_models[models.ids[i]] = {&models.prepared[i].model.mesh,
                                  models.prepared[i].center_of_mass};
  CellFrameParams frame = p.localize.frame;
  frame.detector = p.detector;
  if (!p.calibration.empty()) {
    frame.calibration = ReadCalibration(p.calibration);
    frame.calibration_path = p.calibration;
  }
  std::optional<core::Pose> X_RC = ReadRobotBase(p.cell_config);
  if (!X_RC) X_RC = ReadRobotBase(p.calibration);

  fs::create_directories(fs::path(p.out_dir) / "labels");
  if (p.figures) fs::create_directories(fs::path(p.out_dir) / "figures");
  RunSummary summary;
  // A failed image keeps what it had reached in its JSON (its calibration, its belt) beside the
  // error, so `process` catches here instead of leaving it to ForEachImage.
  auto process = [&](const datasets::BopImage& image) {
    const auto scene_start = Clock::now();
    const std::string name = image.name();
    json j = {{"ok", false}};
    try {
      const datasets::SceneView view = datasets::ReadBopScene(image.scene_dir, image.im_id);
      json timings;
      timings["load"] = Ms(scene_start);
      // The cell frame (the tags by default), then localization in it; a dataset's world that
      // shows no level support plane falls back to the measured plane, as in `localize`.
      const FramedLocalization framed =
          LocalizeInCellFrame(view, frame, library, p.localize, Ms(scene_start));
      const CellFrame& cal = framed.cell;
      timings["calibrate"] = framed.frame_ms;
      j["calibration"] = cal.report;
      j["X_CK"] = datasets::PoseToJson(cal.X_CK);
      j["robot_frame"] = X_RC ? json("R (robot base X_RC given)")
                              : json("R = C: no robot base given (pass --cell with X_RC)");
      j["X_RC"] = datasets::PoseToJson(X_RC.value_or(core::Pose::Identity()));
      const SceneLocalization& loc = framed.localization;
      // The truth, read apart (after inference: not in its time budget) and only for the pose
      // errors and the evaluation at the truth; a malformed file costs those, never the grasps.
      std::vector<datasets::GroundTruth> truth;
      try {
        truth = datasets::ReadBopGroundTruth(image.scene_dir, image.im_id);
      } catch (const core::InputError& e) {
        j["ground_truth_error"] = e.what();
      }
      const perception::Segmentation& seg = loc.segmentation;
      timings["segment"] = loc.segment_ms;
      timings["register"] = loc.register_ms;
      j["belt"] = {{"found", seg.belt_found},
                   {"plane", {seg.plane[0], seg.plane[1], seg.plane[2], seg.plane[3]}}};
      if (!seg.belt_found) throw core::InputError(seg.reason);
      if (!seg.reason.empty()) j["segmentation"] = seg.reason;
      j["segments"] = SegmentsToJson(seg);
      WriteLabelPng((fs::path(p.out_dir) / "labels" / (name + ".png")).string(),
                    perception::ClusterLabels(seg));

      // The Embree scene of a pick pass: belt, rails and every product not picked yet, as
      // registered (a model-free product as the box from its visible points down to the belt).
      // Its geometry ids per product in `geometry` (-1: not in it).
      const auto scene_build = Clock::now();
      ObjectContext ctx;
      ctx.view = &view;
      ctx.models = &models;
      ctx.library = &library;
      ctx.planning = &planning;
      ctx.params = &p;
      ctx.X_CK = cal.X_CK;
      ctx.X_RC = X_RC.value_or(core::Pose::Identity());
      ctx.access.belt_height = -seg.plane.w() / seg.plane.z();
      // The belt and rails of the cell's configuration; without one, a table (the plane only).
      const std::vector<core::TriangleMesh> support =
          view.cell ? geometry::BeltMeshes(view.cell->belt)
                    : std::vector<core::TriangleMesh>{geometry::MakeBox({6.0, 6.0, 0.01})};
      const core::Pose support_pose =
          Translation({0, 0, ctx.access.belt_height - (view.cell ? 0.0 : 0.005)});
      const size_t n_objects = loc.objects.size();
      auto build_scene = [&](geometry::Raycaster& caster, const std::vector<bool>& picked,
                             std::vector<int>& geometry) {
        ctx.access.belt_geometries.clear();
        for (const auto& mesh : support)
          ctx.access.belt_geometries.push_back(caster.Add(mesh, support_pose));
        geometry.assign(n_objects, -1);
        for (size_t o = 0; o < n_objects; ++o) {
          if (picked[o]) continue;
          const registration::PriorRegistration& r = loc.objects[o].registration;
          if (r.found) {
            geometry[o] =
                caster.Add(models.prepared[static_cast<size_t>(r.model)].model.mesh, r.X_CO);
          } else if (loc.objects[o].parts == 1) {
            const perception::Cloud& c = seg.clusters[static_cast<size_t>(loc.objects[o].cluster)];
            Eigen::Vector3d lo = c.points.rowwise().minCoeff(), hi = c.points.rowwise().maxCoeff();
            lo.z() = ctx.access.belt_height;
            // The proxy stays just inside the visible points, so their own rays leave it.
            const Eigen::Vector3d size =
                (hi - lo).cwiseMax(0.002) - Eigen::Vector3d(0.002, 0.002, 0.002);
            geometry[o] = caster.Add(geometry::MakeBox(size.cwiseMax(0.001)),
                                     Translation(0.5 * (lo + hi) - Eigen::Vector3d(0, 0, 0.001)));
          }
        }
        caster.Commit();
      };
      ctx.support = &support;
      ctx.support_pose = support_pose;
      geometry::Raycaster caster;  // pass 0's: every product, also the depth's explanation
      std::vector<bool> picked(n_objects, false);
      std::vector<int> geometry;
      build_scene(caster, picked, geometry);
      ctx.access.scene = &caster;
      ctx.depth_scene = &caster;
      timings["embree_scene"] = Ms(scene_build);

      std::vector<json> objects(n_objects);
      std::vector<std::vector<OverlayObject>> overlays(n_objects);
      std::vector<ObjectOutcome> outcomes(n_objects);
      const std::vector<int> truth_match = PairWithTruth(loc, library, truth, cal.X_CK);
      ctx.truth_match = &truth_match;
      ctx.truth = &truth;
      // The true scene, for the grasps' evaluation at the truth (evaluation only, after inference).
      // Its time is evaluation's, not inference's (left out of the total and the BOP time).
      const std::optional<geometry::Belt> true_belt =
          view.cell ? std::optional<geometry::Belt>(view.cell->belt) : std::nullopt;
      auto truth_start = Clock::now();
      std::optional<TrueGraspScene> true_scene;
      if (!truth.empty()) {
        true_scene.emplace(truth, true_models, true_belt, ctx.access.belt_height, cal.X_CK);
        ctx.true_scene = &*true_scene;
      }
      double evaluation_ms = Ms(truth_start);
      double access_ms = 0, plan_ms = 0;
      auto plan_object = [&](size_t o, int pass) {
        ObjectOutcome outcome;
        outcome.scene = name;
        outcome.index = static_cast<int>(o);
        outcome.pick_pass = pass;
        const perception::Cloud* cluster =
            &seg.clusters[static_cast<size_t>(loc.objects[o].cluster)];
        const std::string figure = p.figures ? (fs::path(p.out_dir) / "figures" /
                                                (name + "_object" + std::to_string(o) + "_top.png"))
                                                   .string()
                                             : std::string();
        json oj;
        overlays[o].clear();
        try {
          oj = GraspObject(ctx, loc.objects[o], cluster, geometry[o], figure, outcome, overlays[o]);
        } catch (const core::InputError& e) {  // this object only: the others go on
          outcome = ObjectOutcome();
          outcome.scene = name;
          outcome.index = static_cast<int>(o);
          outcome.pick_pass = pass;
          outcome.model = "unknown";
          outcome.reason = std::string("planning failed: ") + e.what();
          oj = LocalizedObjectToJson(loc.objects[o], library, cal.X_CK);
          oj["grasped"] = false;
          oj["grasp"] = nullptr;
          oj["grasp_reason"] = outcome.reason;
        }
        if (outcome.at_truth) outcome.at_truth->pick_pass = pass;
        if (oj.contains("at_truth")) oj["at_truth"]["pick_pass"] = pass;
        oj["pick_pass"] = pass;
        if (oj.contains("timings_ms")) {
          access_ms += oj.at("timings_ms").value("accessibility", 0.0);
          plan_ms += oj.at("timings_ms").value("plan", 0.0);
          evaluation_ms += oj.at("timings_ms").value("evaluate_at_truth", 0.0);
        }
        objects[o] = std::move(oj);
        outcomes[o] = std::move(outcome);
      };
      for (size_t o = 0; o < n_objects; ++o) plan_object(o, 0);
      // Pick passes: the products grasped so far are taken off the belt (and, at the truth, the
      // true objects their grasps hold), and the others are planned again, while that helps.
      std::vector<int> picked_truth;
      for (int pass = 1; pass < p.pick_passes; ++pass) {
        bool more = false;
        std::vector<GraspAtTruth> evaluated;
        std::vector<bool> accepted;
        for (size_t o = 0; o < n_objects; ++o) {
          if (!outcomes[o].grasped || picked[o]) continue;
          picked[o] = more = true;
          if (outcomes[o].at_truth) {
            evaluated.push_back(*outcomes[o].at_truth);
            accepted.push_back(true);
          }
        }
        std::vector<size_t> again;
        for (size_t o = 0; o < n_objects; ++o)
          if (!outcomes[o].grasped && outcomes[o].nodes > 0) again.push_back(o);
        if (!more || again.empty()) break;
        const auto pass_build = Clock::now();
        geometry::Raycaster pass_caster;
        build_scene(pass_caster, picked, geometry);
        ctx.access.scene = &pass_caster;
        timings["embree_scene"] = timings["embree_scene"].get<double>() + Ms(pass_build);
        truth_start = Clock::now();
        std::optional<TrueGraspScene> pass_truth;
        if (true_scene) {
          AddPicked(evaluated, accepted, picked_truth);
          pass_truth.emplace(truth, true_models, true_belt, ctx.access.belt_height, cal.X_CK,
                             picked_truth);
          ctx.true_scene = &*pass_truth;
        }
        evaluation_ms += Ms(truth_start);
        json before = json::array();
        for (size_t o = 0; o < n_objects; ++o)
          if (picked[o]) before.push_back(o);
        for (const size_t o : again) {
          plan_object(o, pass);
          objects[o]["picked_before"] = before;
        }
        ctx.access.scene = &caster;
        ctx.true_scene = true_scene ? &*true_scene : nullptr;
      }
      std::vector<OverlayObject> overlay;
      for (auto& v : overlays) overlay.insert(overlay.end(), v.begin(), v.end());
      timings["accessibility"] = access_ms;
      timings["plan"] = plan_ms;
      if (p.figures && !view.gray.data.empty()) {
        const auto fig_start = Clock::now();
        const std::string overlay_path =
            (fs::path(p.out_dir) / "figures" / (name + "_overlay.png")).string();
        DrawSceneOverlay(view.gray, view.camera, cal.X_CK, overlay, overlay_path);
        j["overlay"] = fs::path(overlay_path).filename().string();
        timings["overlay"] = Ms(fig_start);
      }
      const double seconds = (Ms(scene_start) - evaluation_ms) / 1e3;
      timings["total"] = 1e3 * seconds;
      if (true_scene) timings["evaluate_at_truth"] = evaluation_ms;  // beside the total
      j["objects"] = json(objects);
      j["timings_ms"] = timings;
      // What the summary's tally at the truth needs of the image besides its objects.
      j["ground_truth_objects"] = truth.size();
      j["truth_objects_without_model"] = true_scene ? true_scene->missing_models() : 0;
      j["ok"] = true;
    } catch (const std::exception& e) {  // input errors, bugs, the system: report, go on
      SetImageError(j, e);
    }
    return j;
  };
  BatchParams bp = batch_params;
  bp.outputs_complete = [&](const std::string& name) {
    return fs::exists(fs::path(p.out_dir) / "labels" / (name + ".png"));
  };
  const BatchSummary batch = ForEachImage(images, p.out_dir, process, bp);
  std::string csv;
  json summary_json;
  summary = SummarizeRun(batch, csv, summary_json);
  datasets::WriteTextFile((fs::path(p.out_dir) / "poses_bop19.csv").string(), csv);
  summary.seconds = Ms(start) / 1e3;
  AddBatchKeys(summary_json, "run", bp, batch);
  summary_json["seconds"] = summary.seconds;
  datasets::WriteJsonFile((fs::path(p.out_dir) / "summary.json").string(), summary_json);
  return summary;
}

RunSummary SummarizeRun(const BatchSummary& batch, std::string& csv, json& summary_json) {
  // The summary, the table and the BOP file from the images' JSONs (a resumed run's too);
  // a failed image adds nothing half-way.
  RunSummary summary;
  csv = "scene_id,im_id,obj_id,score,R,t,time\n";
  json stage_totals = json::object();
  for (const json& image : batch.results) {
    if (!image.value("ok", false) || !image.contains("objects")) continue;
    csv += BopRowsFromJson(image);
    for (const auto& [stage, ms] : image.at("timings_ms").items())
      stage_totals[stage] = stage_totals.value(stage, 0.0) + ms.get<double>();
    std::vector<GraspAtTruth> accepted;
    const json& objects = image.at("objects");
    for (size_t o = 0; o < objects.size(); ++o) {
      ObjectOutcome outcome =
          OutcomeFromJson(image.at("image").get<std::string>(), static_cast<int>(o), objects[o]);
      summary.objects++;
      summary.grasped += outcome.grasped ? 1 : 0;
      if (outcome.grasped && outcome.at_truth) accepted.push_back(*outcome.at_truth);
      summary.outcomes.push_back(std::move(outcome));
    }
    summary.at_truth.AddImage(image.value("ground_truth_objects", 0), accepted);
    summary.at_truth.without_model += image.value("truth_objects_without_model", 0);
  }
  summary.resumed = batch.resumed;
  summary.scenes = batch.images;
  summary.scenes_failed = batch.failed;
  summary.internal_errors = batch.internal_errors;
  for (const json& f : batch.failures)
    summary.scene_errors.push_back(f.at("image").get<std::string>() + ": " +
                                   f.at("error").get<std::string>());
  json mean_stage = json::object();
  const int ok_scenes = summary.scenes - summary.scenes_failed;
  for (auto& [stage, ms] : stage_totals.items())
    mean_stage[stage] = ms.get<double>() / std::max(1, ok_scenes);
  const json at_truth = summary.at_truth.ToJson();
  summary_json = {{"scenes", summary.scenes},
                  {"scenes_failed", summary.scenes_failed},
                  {"resumed", summary.resumed},
                  {"internal_errors", summary.internal_errors},
                  {"scene_errors", summary.scene_errors},
                  {"objects", summary.objects},
                  {"grasped", summary.grasped},
                  {"ground_truth_objects", summary.at_truth.ground_truth_objects},
                  {"holds_at_truth", summary.at_truth.held},
                  {"accessible_at_truth", summary.at_truth.accessible},
                  {"robust", summary.at_truth.robust},
                  {"robust_share_of_ground_truth", at_truth.at("robust_share")},
                  {"at_truth", at_truth},
                  {"mean_stage_ms_per_scene", mean_stage}};
  return summary;
}

std::string SummaryTable(const RunSummary& s) {
  std::ostringstream out;
  char line[400];
  std::snprintf(line, sizeof(line), "%-13s %3s %-22s %9s %8s %8s %9s %11s %8s  %s\n", "image",
                "obj", "model", "rot[deg]", "t[mm]", "SSM[mm]", "epsilon", "accessible", "time[ms]",
                "grasp");
  out << line;
  auto opt = [](const std::optional<double>& v, const char* fmt) {
    char b[32];
    if (!v) return std::string("-");
    std::snprintf(b, sizeof(b), fmt, *v);
    return std::string(b);
  };
  for (const ObjectOutcome& o : s.outcomes) {
    std::string grasp = o.grasped ? "ok" : "NO: " + o.reason;
    if (o.grasped && o.pick_pass > 0) grasp += " (pick pass " + std::to_string(o.pick_pass) + ")";
    if (o.grasped && o.at_truth)
      grasp += o.at_truth->robust ? ", robust"
               : o.at_truth->check.holds
                   ? ", holds (SSM kept " +
                         std::to_string(static_cast<int>(100 * o.at_truth->check.ssm_kept)) + " %)"
                   : ", NOT holding at truth: " + o.at_truth->check.reason;
    if (grasp.size() > 70) grasp = grasp.substr(0, 67) + "...";
    std::snprintf(line, sizeof(line), "%-13s %3d %-22s %9s %8s %8.2f %9.4f %5d/%-5d %8.1f  %s\n",
                  o.scene.c_str(), o.index, o.model.c_str(),
                  opt(o.rotation_error_deg, "%.2f").c_str(),
                  opt(o.translation_error_mm, "%.2f").c_str(), 1e3 * o.ssm, o.epsilon, o.accessible,
                  o.nodes, o.time_ms, grasp.c_str());
    out << line;
  }
  std::snprintf(line, sizeof(line),
                "%d scenes (%d failed), %d objects, %d grasped (verified, accessible, force "
                "closed)",
                s.scenes, s.scenes_failed, s.objects, s.grasped);
  out << line;
  std::snprintf(line, sizeof(line), "; %.1f s\n", s.seconds);
  out << line;
  out << s.at_truth.Line();
  for (const std::string& e : s.scene_errors) out << "  failed scene " << e << "\n";
  return out.str();
}

}  // namespace stablegrasp::pipeline
