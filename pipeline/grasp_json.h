#pragma once
/// @file The self-describing grasp JSON: enough to recompute SSM and epsilon from the file alone.

#include <nlohmann/json.hpp>

#include "grasp/planner.h"

namespace stablegrasp::pipeline {

/// Keys: units, fingers, mu, cone_edges, gravity, center_of_mass, torque_scale, contacts (node,
/// position, normal (outward), inward_normal, cone (unit force directions), force (N) and
/// force_vector), ssm, epsilon, force_closure, reason, initial {ssm, contacts}, method, seed,
/// evaluations, generations, time_ms, plus closure_criterion, closure_tests, hand, mass,
/// wrench_hull. Positions are metres in the frame of the nodes.
nlohmann::json GraspToJson(const grasp::GraspProblem& problem, const grasp::PlanResult& plan,
                           const grasp::PlannerParams& params);

}  // namespace stablegrasp::pipeline
