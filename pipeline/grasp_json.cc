#include "pipeline/grasp_json.h"

#include <cmath>

#include "datasets/json_io.h"
#include "grasp/friction_cone.h"

namespace stablegrasp::pipeline {
namespace {

using nlohmann::json;

constexpr auto Vec = datasets::VectorToJson;

json Contacts(const grasp::GraspProblem& p, const grasp::Configuration& c,
              const grasp::FingerForces* forces) {
  json out = json::array();
  for (size_t i = 0; i < c.nodes.size(); ++i) {
    const int node = c.nodes[i];
    const Eigen::Vector3d n = p.nodes.normals.col(node).normalized();
    const Eigen::Matrix3Xd cone = grasp::FrictionConeEdges(n, p.mu, p.cone_edges);
    json edges = json::array();
    for (int j = 0; j < cone.cols(); ++j) edges.push_back(Vec(cone.col(j)));
    json contact = {{"node", node},
                    {"position", Vec(p.nodes.positions.col(node))},
                    {"normal", Vec(n)},
                    {"inward_normal", Vec(-n)},
                    {"cone", edges}};
    if (forces != nullptr && forces->feasible) {
      contact["force"] = forces->normal_forces[i];
      contact["force_vector"] = Vec(forces->forces[i]);
    } else {
      contact["force"] = nullptr;
    }
    out.push_back(contact);
  }
  return out;
}

std::string CriterionName(grasp::ClosureCriterion c) {
  return c == grasp::ClosureCriterion::kWrench ? "wrench" : "eq2";
}

}  // namespace

json GraspToJson(const grasp::GraspProblem& p, const grasp::PlanResult& plan,
                 const grasp::PlannerParams& params) {
  const bool have_forces = p.mass > 0 && plan.forces.feasible;
  json j = {
      {"units", "m"},
      {"fingers", p.fingers},
      {"mu", p.mu},
      {"cone_edges", p.cone_edges},
      {"gravity", Vec(p.gravity.normalized())},
      {"center_of_mass", Vec(p.center_of_mass)},
      {"torque_scale", plan.torque_scale},
      {"contacts", Contacts(p, plan.best, have_forces ? &plan.forces : nullptr)},
      {"ssm", plan.best.ssm},
      {"epsilon", plan.hull.epsilon},
      {"force_closure", plan.force_closure},
      {"min_epsilon", params.min_epsilon},
      {"reason", plan.reason},
      {"initial", {{"ssm", plan.initial.ssm}, {"contacts", Contacts(p, plan.initial, nullptr)}}},
      {"method", grasp::ToString(params.method)},
      {"seed", params.seed},
      {"evaluations", plan.evaluations},
      {"generations", plan.generations},
      {"time_ms", plan.time_ms},
      {"closure_criterion", CriterionName(params.criterion)},
      {"closure_tests", plan.closure_tests},
      {"complete", plan.complete},
      {"proven_optimal", plan.proven_optimal},
      {"bound_steps", plan.bound_steps},
      {"fallback_ga", plan.fallback_ga},
      {"stage_ms",
       {{"search", plan.times.search},
        {"bound", plan.times.bound},
        {"hull", plan.times.hull},
        {"forces", plan.times.forces}}},
      {"nodes", p.nodes.size()},
      {"hand", {{"max_span", p.hand.max_span}, {"min_spacing", p.hand.min_spacing}}},
      {"wrench_hull",
       {{"facets", plan.hull.facets}, {"signed_distance", plan.hull.signed_distance}}}};
  j["mass"] = p.mass > 0 ? json(p.mass) : json(nullptr);
  j["max_normal_force"] = have_forces ? json(plan.forces.max_normal_force) : json(nullptr);
  if (p.mass > 0 && !plan.forces.feasible) j["forces_reason"] = plan.forces.reason;
  return j;
}

}  // namespace stablegrasp::pipeline
