// run's stage for one product (PlanObject): the nodes it is planned over, their accessibility,
// the plan and its verification (replanned without the nodes that failed), the report.

#include <cmath>
#include <filesystem>
#include <numbers>

#include "core/error.h"
#include "core/process.h"
#include "datasets/json_io.h"
#include "grasp/footprint.h"
#include "pipeline/figures.h"
#include "pipeline/grasp_json.h"
#include "pipeline/run_stages.h"

namespace stablegrasp::pipeline {
namespace {

namespace fs = std::filesystem;
using core::Clock;
using nlohmann::json;
constexpr auto Ms = core::MillisecondsSince;
constexpr auto Vec = datasets::VectorToJson;
constexpr int kMaxAlternatives = 2;

/// The grasp problem of this run's hand, before the product's nodes.
grasp::GraspProblem NewProblem(const RunParams& p) {
  grasp::GraspProblem problem;
  // Planned with conservative cones, so that small pose errors keep the grasp closed.
  problem.mu = p.mu * p.friction_margin;
  problem.fingers = p.fingers;
  problem.gravity = {0, 0, -1};  // -z of the cell
  problem.hand.min_spacing = std::max(problem.hand.min_spacing, 2 * p.fingertip.radius);
  problem.hand.fingertip_radius = p.fingertip.radius;
  problem.hand.approach_distance = p.fingertip.approach_distance;
  return problem;
}

/// What a product is planned over: its nodes in the cell frame, each node's friction (empty:
/// problem.mu everywhere) and whether it is left out in a concave crease (empty: none).
struct ObjectNodes {
  core::SurfaceNodes nodes_C;
  std::vector<double> node_mu;
  std::vector<bool> crease;
  std::string model;  ///< Library name, "model-free" or "unknown" (then not planned).
  bool model_free{false};
  std::string reason;  ///< Why it is not planned.
};

/// A registered product: the library's samples at its pose; each node's cone kept against how
/// far the normal its fingertip meets may turn under the pose's error (grasp::Footprint: wide on
/// and near edges and ribs); full cones without.
ObjectNodes ModelNodes(const PlanningScene& scene, const registration::PriorRegistration& r,
                       grasp::GraspProblem& problem, json& j) {
  const RunParams& p = scene.params;
  const registration::LibraryModel& m = scene.models.library.model(r.model);
  const PlanningModel& pm = scene.models.planning[static_cast<size_t>(r.model)];
  ObjectNodes out;
  out.nodes_C.positions = r.X_CO * m.samples.positions;
  out.nodes_C.normals = r.X_CO.linear() * m.samples.normals;
  if (p.footprint) out.node_mu = grasp::FootprintFriction(pm.footprint, problem.mu);
  if (p.footprint && p.crease_check) out.crease = pm.footprint.crease;
  problem.center_of_mass = r.X_CO * pm.center_of_mass_O;
  problem.mass = pm.mass;
  out.model = m.name;
  j["model_free"] = false;
  j["center_of_mass_source"] = "CAD model";
  return out;
}

/// Model-free: the visible points with their normals; the centre of mass under the visible top,
/// half way down to the belt.
ObjectNodes ClusterNodes(const PlanningScene& scene, const perception::Cloud& cluster,
                         grasp::GraspProblem& problem, json& j) {
  const RunParams& p = scene.params;
  ObjectNodes out;
  out.nodes_C.positions = cluster.points;
  out.nodes_C.normals = cluster.normals.cols() == cluster.size()
                            ? cluster.normals
                            : perception::EstimateNormals(cluster.points, scene.X_CK.translation());
  if (p.footprint) {
    const grasp::Footprint fp = grasp::ComputeFootprint(out.nodes_C, FootprintFor(p));
    out.node_mu = grasp::FootprintFriction(fp, problem.mu);
  }
  const Eigen::Vector3d mean = cluster.points.rowwise().mean();
  const double belt = scene.access.belt_height;
  problem.center_of_mass = {mean.x(), mean.y(), belt + 0.5 * (mean.z() - belt)};
  out.model = "model-free";
  out.model_free = true;
  j["model_free"] = true;
  j["center_of_mass_source"] = "visible points (half way from their mean height to the belt)";
  return out;
}

ObjectNodes NodesOf(const PlanningScene& scene, const LocalizedObject& object,
                    const perception::Cloud& cluster, grasp::GraspProblem& problem, json& j) {
  if (object.registration.found) return ModelNodes(scene, object.registration, problem, j);
  if (object.parts == 1 && cluster.size() >= scene.params.fingers)
    return ClusterNodes(scene, cluster, problem, j);
  ObjectNodes out;
  out.model = "unknown";
  out.reason = object.parts > 1 ? "part of a touching cluster that no model explains: not planned"
                                : "too few points to plan on";
  j["model_free"] = false;
  return out;
}

/// Accessibility of every node; the reachable ones, but not those in a concave crease (a model's
/// clean samples only: on a cluster's measured normals a crease is as often noise, and there the
/// cone is narrowed).
struct Reach {
  grasp::Accessibility access;
  std::vector<int> reachable;
  int in_crease{0};
};
Reach ReachOf(const PlanningScene& scene, int geometry, const ObjectNodes& n, json& j) {
  const RunParams& p = scene.params;
  Reach out;
  out.access =
      grasp::ComputeAccessibility(scene.access, geometry, n.nodes_C, p.fingertip, n.model_free);
  json counts;
  for (int c = 0; c < grasp::kAccessClasses; ++c)
    counts[grasp::ToString(static_cast<grasp::Access>(c))] =
        out.access.counts[static_cast<size_t>(c)];
  j["accessibility"] = {{"nodes", n.nodes_C.positions.cols()},
                        {"reachable", out.access.reachable()},
                        {"counts", counts},
                        {"fingertip_radius", p.fingertip.radius},
                        {"approach_distance", p.fingertip.approach_distance},
                        {"time_ms", out.access.time_ms}};
  for (const int i : out.access.ReachableNodes())
    if (!n.crease.empty() && n.crease[static_cast<size_t>(i)])
      ++out.in_crease;
    else
      out.reachable.push_back(i);
  j["accessibility"]["reachable_in_crease"] = out.in_crease;
  return out;
}

/// The registration's alternative poses (at most kMaxAlternatives), each in a scene of its own.
AlternativePoses AlternativesOf(const PlanningScene& scene,
                                const registration::PriorRegistration& r) {
  AlternativePoses alternatives;
  if (!r.found || !scene.params.check_alternatives) return alternatives;
  const auto& mesh = scene.models.loaded.prepared[static_cast<size_t>(r.model)].model.mesh;
  const PlanningModel& pm = scene.models.planning[static_cast<size_t>(r.model)];
  for (const core::Pose& X : r.alternatives) {
    if (static_cast<int>(alternatives.size()) == kMaxAlternatives) break;
    auto alt = std::make_unique<AlternativePose>();
    for (const auto& belt : scene.support)
      alt->access.belt_geometries.push_back(alt->caster.Add(belt, scene.support_pose));
    alt->geometry = alt->caster.Add(mesh, X);
    alt->caster.Commit();
    alt->access.scene = &alt->caster;
    alt->access.belt_height = scene.access.belt_height;
    alt->center_of_mass_C = X * pm.center_of_mass_O;
    alt->turn_deg = Eigen::AngleAxisd(X.linear().transpose() * r.X_CO.linear()).angle() * 180 /
                    std::numbers::pi;
    alternatives.push_back(std::move(alt));
  }
  return alternatives;
}

/// One plan and what came of it; the planner's nodes are `usable` of the posed product's.
struct Attempt {
  grasp::PlanResult plan;
  std::vector<int> chosen;
  core::SurfaceNodes contacts;
  core::Points3 approach;
  std::vector<int> object_nodes, usable;
  json verification;
  std::string reason;  ///< Why the verification turned it down ("" when it passed).
};

/// The plan-and-verify loop's state: the problem (its nodes the usable ones), the attempt, the
/// first attempt that passed all but an alternative pose, the tallies.
struct Planning {
  const PlanningScene& scene;
  const ObjectNodes& nodes;
  const grasp::Accessibility& access;
  int geometry{-1};
  grasp::GraspProblem problem;
  AlternativePoses alternatives;
  Attempt attempt;
  std::optional<Attempt> fallback;
  json rejected = json::array();
  double plan_ms{0}, verify_ms{0};
  int replans{0};
};

/// The planner's nodes: the usable ones of the posed object's.
void SetProblemNodes(Planning& s, const std::vector<int>& usable) {
  grasp::GraspProblem& problem = s.problem;
  problem.nodes.positions = s.nodes.nodes_C.positions(Eigen::all, usable);
  problem.nodes.normals = s.nodes.nodes_C.normals(Eigen::all, usable);
  problem.approach = s.access.approach(Eigen::all, usable);
  problem.node_mu.clear();
  if (!s.nodes.node_mu.empty())
    for (const int i : usable) problem.node_mu.push_back(s.nodes.node_mu[static_cast<size_t>(i)]);
}

void Plan(Planning& s) {
  Attempt& a = s.attempt;
  a.verification = json::object();  // this attempt's checks only
  SetProblemNodes(s, a.usable);
  const auto plan_start = Clock::now();
  a.plan = grasp::PlanGrasp(s.problem, s.scene.params.planner);
  s.plan_ms += Ms(plan_start);
  a.chosen = a.plan.best.nodes;
  a.contacts.positions = s.problem.nodes.positions(Eigen::all, a.chosen);
  a.contacts.normals = s.problem.nodes.normals(Eigen::all, a.chosen);
  a.approach = s.problem.approach(Eigen::all, a.chosen);
  a.object_nodes.clear();
  for (const int c : a.chosen) a.object_nodes.push_back(a.usable[static_cast<size_t>(c)]);
  a.reason.clear();
}

/// The fingers whose neighbourhoods go for the next plan; nothing when planning stops here.
std::optional<std::vector<int>> Judge(Planning& s, int attempt) {
  Attempt& a = s.attempt;
  const RunParams& p = s.scene.params;
  if (!a.plan.force_closure) {
    // Closed by the search's LP but not by the final 6-D check (marginal, or open): the same
    // turn-down as a failed verification, all its contacts' neighbourhoods out. Nothing closed
    // at all: planning again would find nothing either.
    if (!a.plan.best.closure || attempt == p.max_replans) return std::nullopt;
    s.rejected.push_back(a.plan.reason);
    std::vector<int> all;
    for (int f = 0; f < static_cast<int>(a.chosen.size()); ++f) all.push_back(f);
    return all;
  }
  if (!grasp::IsStable(a.plan)) {
    // Force closed, but no placement of the reachable nodes has the centre of mass inside the
    // fingertips' support polygon: not a stable grasp, and planning again on fewer nodes finds
    // no larger SSM.
    a.reason = grasp::NoStableGraspReason(a.plan);
    s.rejected.push_back(a.reason);
    return std::nullopt;
  }
  const auto verify_start = Clock::now();
  const GraspVerification v = VerifyGrasp(
      s.scene, {s.geometry, s.nodes.model_free, a.contacts, a.approach, s.problem, a.plan.torque_scale},
      s.alternatives);
  s.verify_ms += Ms(verify_start);
  a.verification = v.report;
  if (v.failing.empty()) return std::nullopt;
  if (v.alternatives_only && !s.fallback) {
    s.fallback = a;
    s.fallback->reason = v.reason;
  }
  a.reason = v.reason;
  s.rejected.push_back(v.reason);
  if (attempt == p.max_replans) return std::nullopt;
  return v.failing;
}

/// The usable nodes without those within a fingertip's width of the failing contacts.
std::vector<int> WithoutNear(const Planning& s, const std::vector<int>& failing) {
  std::vector<int> keep;
  const double width = 2 * s.scene.params.fingertip.radius;
  for (const int i : s.attempt.usable) {
    bool near = false;
    for (const int f : failing)
      near = near ||
             (s.nodes.nodes_C.positions.col(i) - s.attempt.contacts.positions.col(f)).norm() < width;
    if (!near) keep.push_back(i);
  }
  return keep;
}

/// Plan, then verify what the planner did not use; a contact that fails takes the nodes within
/// a fingertip's width of it out, and the planner goes again (RunParams::max_replans times at
/// most). No replan closed in every alternative pose: the first grasp that passed all else.
void PlanAndVerify(Planning& s, const std::vector<int>& reachable) {
  s.attempt.usable = reachable;
  for (int attempt = 0;; ++attempt) {
    Plan(s);
    if (s.attempt.chosen.empty()) break;
    const std::optional<std::vector<int>> failing = Judge(s, attempt);
    if (!failing) break;
    ++s.replans;
    s.attempt.usable = WithoutNear(s, *failing);
    if (static_cast<int>(s.attempt.usable.size()) < s.scene.params.fingers) break;
  }
  if ((!s.attempt.plan.force_closure || !s.attempt.reason.empty()) && s.fallback) {
    const std::string why = s.fallback->reason;
    s.attempt = *s.fallback;
    SetProblemNodes(s, s.attempt.usable);
    s.attempt.verification["alternatives_failed"] = why;
    s.attempt.reason.clear();
  }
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

/// The grasp's report: the plan (GraspToJson), its contacts in C, R and O, its quality with the
/// full friction coefficient (closure at the planning one implies it) and whether it is taken.
bool ReportGrasp(const Planning& s, const registration::PriorRegistration& r, json& j) {
  const RunParams& p = s.scene.params;
  const Attempt& a = s.attempt;
  json g = GraspToJson(s.problem, a.plan, p.planner);
  g["frame"] = "C";
  g["object_nodes"] = a.object_nodes;
  if (!s.problem.node_mu.empty()) {
    // The friction each contact's cone kept (the footprint's narrowing of planning_mu).
    json kept = json::array();
    for (const int c : a.chosen) kept.push_back(s.problem.node_mu[static_cast<size_t>(c)]);
    g["contact_mu"] = kept;
  }
  j["grasp"] = g;
  const core::SurfaceNodes& c = a.contacts;
  j["contacts"] = {
      {"C", ContactsInFrame(core::Pose::Identity(), c.positions, c.normals, a.approach)},
      {"R", ContactsInFrame(s.scene.X_RC, c.positions, c.normals, a.approach)}};
  if (r.found)
    j["contacts"]["O"] = ContactsInFrame(r.X_CO.inverse(), c.positions, c.normals, a.approach);
  grasp::GraspProblem full_friction = s.problem;
  full_friction.mu = p.mu;
  full_friction.node_mu.clear();  // the nominal friction, as reported
  const grasp::ContactQuality quality =
      a.chosen.empty() ? grasp::ContactQuality{}
                       : grasp::EvaluateContacts(full_friction, a.chosen, p.planner.min_epsilon);
  j["ssm"] = a.plan.best.ssm;
  j["mu"] = p.mu;
  j["planning_mu"] = s.problem.mu;
  j["epsilon"] = quality.hull.epsilon;
  j["force_closure"] = a.plan.force_closure;
  const bool grasped = a.plan.force_closure && a.reason.empty();
  j["grasped"] = grasped;
  if (!a.plan.force_closure)
    j["grasp_reason"] = a.plan.reason;
  else if (!a.reason.empty())
    j["grasp_reason"] = a.reason;
  return grasped;
}

/// The paper's figures of the grasp beside `figure_path` (its top view, Fig. 5): the 3D view
/// (Fig. 4) and, for a closed grasp, the wrench space (Fig. 6).
void DrawFigures(const Planning& s, const std::string& figure_path, json& j) {
  const grasp::PlanResult& plan = s.attempt.plan;
  DrawTopView(s.problem, plan, figure_path);
  j["figure"] = fs::path(figure_path).filename().string();
  const fs::path f(figure_path);
  auto beside = [&](const char* suffix) {
    return (f.parent_path() /
            (f.stem().string().substr(0, f.stem().string().rfind("_top")) + suffix))
        .string();
  };
  const std::string view3d = beside("_3d.png");
  Draw3DView(s.problem, plan, view3d);
  j["figure_3d"] = fs::path(view3d).filename().string();
  if (plan.force_closure) {
    const std::string wrench = beside("_wrench.png");
    DrawWrenchSpace(s.problem, plan, wrench);
    j["figure_wrench"] = fs::path(wrench).filename().string();
  }
}

/// A product that is not planned: why, and its timings so far.
ObjectGrasp NotPlanned(json j, const std::string& reason, json timings, int nodes) {
  j["grasped"] = false;
  j["grasp"] = nullptr;
  j["grasp_reason"] = reason;
  j["timings_ms"] = std::move(timings);
  return {std::move(j), false, nodes, std::nullopt};
}

}  // namespace

ObjectGrasp PlanObject(const PlanningScene& scene, const LocalizedObject& object,
                       const perception::Cloud& cluster, int geometry,
                       const std::string& figure_path) {
  const RunParams& p = scene.params;
  const registration::PriorRegistration& r = object.registration;
  json j = LocalizedObjectToJson(object, scene.models.library, scene.X_CK);
  const auto start = Clock::now();
  grasp::GraspProblem problem = NewProblem(p);
  const ObjectNodes nodes = NodesOf(scene, object, cluster, problem, j);
  if (!nodes.reason.empty())
    return NotPlanned(std::move(j), nodes.reason,
                      {{"register", object.time_ms}, {"total", object.time_ms + Ms(start)}}, 0);
  j["center_of_mass_C"] = Vec(problem.center_of_mass);
  const int n_nodes = static_cast<int>(nodes.nodes_C.positions.cols());
  const Reach reach = ReachOf(scene, geometry, nodes, j);
  json timings = {{"register", object.time_ms}, {"accessibility", reach.access.time_ms}};
  if (static_cast<int>(reach.reachable.size()) < p.fingers)
    return NotPlanned(std::move(j),
                      "only " + std::to_string(reach.reachable.size()) + " of " +
                          std::to_string(n_nodes) + " nodes are reachable by a fingertip" +
                          (reach.in_crease > 0 ? " outside a concave crease" : ""),
                      timings, n_nodes);
  Planning s{scene, nodes, reach.access, geometry, std::move(problem), {}, {}, std::nullopt};
  s.alternatives = AlternativesOf(scene, r);
  PlanAndVerify(s, reach.reachable);
  s.attempt.verification["replans"] = s.replans;
  s.attempt.verification["rejected"] = s.rejected;
  j["grasp_verification"] = s.attempt.verification;
  timings["plan"] = s.plan_ms;
  timings["verify"] = s.verify_ms;
  const bool grasped = ReportGrasp(s, r, j);
  if (!figure_path.empty() && !s.attempt.chosen.empty()) {
    const auto fig_start = Clock::now();
    DrawFigures(s, figure_path, j);
    timings["figure"] = Ms(fig_start);
  }
  OverlayObject overlay{nodes.model, s.problem.center_of_mass, s.attempt.contacts.positions,
                        grasped};
  timings["total"] = object.time_ms + Ms(start);
  j["timings_ms"] = timings;
  return {std::move(j), grasped, n_nodes, std::move(overlay)};
}

}  // namespace stablegrasp::pipeline
