#include "grasp/planner.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <sstream>
#include <utility>

#include "core/error.h"
#include "core/random.h"
#include "grasp/baseline_search.h"
#include "grasp/evaluator.h"
#include "grasp/exact_search.h"
#include "grasp/friction_cone.h"
#include "grasp/genetic.h"
#include "grasp/individual.h"
#include "grasp/support_polygon.h"

namespace stablegrasp::grasp {
namespace {

using core::Rng;
using internal::Evaluator;
using internal::Individual;
using internal::SearchResult;
using Clock = std::chrono::steady_clock;

double Ms(Clock::time_point since) {
  return std::chrono::duration<double, std::milli>(Clock::now() - since).count();
}

Configuration ToConfiguration(const Individual& ind, int n) {
  Configuration c;
  c.nodes.assign(ind.nodes.begin(), ind.nodes.begin() + n);
  c.ssm = ind.ssm;
  c.hand_ok = ind.hand_ok;
  c.closure = ind.closure;
  return c;
}

/// @throws core::InputError for an invalid problem or parameters.
void ValidatePlan(const GraspProblem& problem, const PlannerParams& params) {
  ValidateProblem(problem);
  core::ThrowInputErrorUnless(params.population >= 2 && params.offspring >= 1,
                              "the GA needs a population >= 2 and >= 1 offspring per generation");
  core::ThrowInputErrorUnless(params.max_evaluations >= 0, "the evaluation budget must be >= 0");
  core::ThrowInputErrorUnless(params.method != Method::kRandom || params.max_evaluations > 0,
                              "random search needs an evaluation budget (--evaluations N)");
}

/// The method that runs.
Method ResolveMethod(const PlannerParams& params, int node_count) {
  // auto over exact's node limit tries no proof: it is the GA.
  return params.method == Method::kAuto && node_count > params.exact_limit ? Method::kGenetic
                                                                           : params.method;
}

/// The GA of `params`; its generations and history go into `result`.
SearchResult RunGenetic(Evaluator& eval, const PlannerParams& params, Rng& rng,
                        PlanResult& result) {
  internal::GeneticResult ga =
      internal::RunGenetic(eval, params, rng, eval.problem().nodes.positions);
  result.generations = ga.generations;
  result.best_ssm_history = std::move(ga.best_ssm_history);
  return {ga.best, ga.initial};
}

/// The proof gave up: the short GA's incumbent alone would be a weaker answer than the GA's, so
/// the full GA runs too (from the seed, as --method ga would) and the better of the two is
/// returned (not proven): never worse than the GA alone.
void FallBackToGenetic(Evaluator& eval, const PlannerParams& params, Individual& best,
                       PlanResult& result) {
  const auto ga_start = Clock::now();
  Rng full_rng(params.seed);
  const internal::GeneticResult full =
      internal::RunGenetic(eval, params, full_rng, eval.problem().nodes.positions);
  if (Better(full.best, best)) best = full.best;
  result.generations += full.generations;
  result.fallback_ga = true;
  result.times.search += Ms(ga_start);
}

/// kExact and kAuto: a short GA for an incumbent, the branch and bound from it to the proven
/// optimum, and the full GA as well when the proof gives up. The search's fields of `result`
/// (times included) are set here.
SearchResult RunExact(Method method, Evaluator& eval, const PlannerParams& params, Rng& rng,
                      Clock::time_point start, PlanResult& result) {
  if (eval.node_count() > params.exact_limit) {
    std::ostringstream msg;
    msg << "exact search over " << eval.node_count() << " nodes (limit " << params.exact_limit
        << "): use --method ga, or fewer nodes (--spacing)";
    throw core::InputError(msg.str());
  }
  // The incumbent only has to be good, not best: a short GA (without one the bound took
  // longer on plan_bench's closure).
  PlannerParams quick = params;
  quick.population = std::min(params.population, 60);
  quick.offspring = std::min(params.offspring, 30);
  quick.stall_generations = std::min(params.stall_generations, 8);
  SearchResult found = RunGenetic(eval, quick, rng, result);
  result.times.search = Ms(start);
  const auto bound_start = Clock::now();
  const bool automatic = method == Method::kAuto;
  const internal::ExactResult exact = internal::ExactSearch(
      eval, found.best, automatic ? params.auto_max_steps : params.exact_max_steps,
      automatic ? params.auto_max_tests : params.exact_max_tests);
  found.best = exact.best;
  result.proven_optimal = exact.proven;
  result.bound_steps = exact.steps;
  result.times.bound = Ms(bound_start);
  result.complete = result.proven_optimal;
  if (!result.proven_optimal) FallBackToGenetic(eval, params, found.best, result);
  return found;
}

/// Runs `method`; sets the search's fields of `result` (generations, completeness, proof, the
/// search and bound times).
SearchResult Search(Method method, Evaluator& eval, const PlannerParams& params, Rng& rng,
                    Clock::time_point start, PlanResult& result) {
  SearchResult found;
  switch (method) {
    case Method::kGenetic:
      found = RunGenetic(eval, params, rng, result);
      break;
    case Method::kRandom:
      found = internal::RandomSearch(eval, params, rng);
      break;
    case Method::kExhaustive:
      found = internal::ExhaustiveSearch(eval, params);
      result.complete = found.complete;
      result.proven_optimal = result.complete;
      break;
    case Method::kAuto:
    case Method::kExact:
      return RunExact(method, eval, params, rng, start, result);
  }
  result.times.search = Ms(start);
  return found;
}

/// Why the returned grasp (of fitness tier `tier`, checked in `result.hull`) is not force
/// closure; empty when it is.
std::string FailureReason(const GraspProblem& problem, const PlannerParams& params, int tier,
                          const PlanResult& result) {
  std::ostringstream why;
  if (tier == 0) {
    why << "no configuration found within the hand limits (span <= " << problem.hand.max_span
        << " m, spacing >= " << problem.hand.min_spacing << " m"
        << (problem.hand.fingertip_radius > 0 ? ", approach paths apart" : "") << ")";
  } else if (tier == 1) {
    why << "no force-closure configuration found in " << result.evaluations
        << " evaluations (mu = " << problem.mu << ", " << problem.fingers << " fingers)";
  } else if (!result.hull.force_closure) {
    why << "the best configuration fails the wrench-hull check: " << result.hull.reason;
  } else if (result.hull.epsilon < params.min_epsilon) {
    why << "the best configuration is closed only marginally: epsilon " << result.hull.epsilon
        << " is below the minimum " << params.min_epsilon;
  }
  return why.str();
}

/// The final checks of the returned grasp `best`: the wrench hull and force closure, the reason
/// when it fails, and the finger forces when the mass is known (with their times).
void CheckReturnedGrasp(const Evaluator& eval, const Individual& best, const PlannerParams& params,
                        PlanResult& result) {
  const GraspProblem& problem = eval.problem();
  // Liu's check of the returned grasp: the 6-D wrench hull.
  const auto hull_start = Clock::now();
  const core::Points3 pos = eval.Gather(best.nodes, problem.nodes.positions);
  const core::Points3 nrm = eval.Gather(best.nodes, problem.nodes.normals);
  result.hull = AnalyzeWrenchHull(PrimitiveWrenches(pos, nrm, problem.center_of_mass,
                                                    eval.Friction(best.nodes), problem.cone_edges,
                                                    result.torque_scale));
  result.force_closure =
      best.tier == 2 && result.hull.force_closure && result.hull.epsilon >= params.min_epsilon;
  result.times.hull = Ms(hull_start);
  result.reason = FailureReason(problem, params, best.tier, result);
  const auto forces_start = Clock::now();
  if (problem.mass > 0)
    result.forces = SolveFingerForces(pos, nrm, problem.center_of_mass, problem.gravity, problem.mu,
                                      problem.cone_edges, problem.mass);
  result.times.forces = Ms(forces_start);
}

}  // namespace

ContactQuality EvaluateContacts(const GraspProblem& problem, const std::vector<int>& nodes,
                                double min_epsilon) {
  ValidateProblem(problem);
  core::Points3 pos(3, static_cast<Eigen::Index>(nodes.size()));
  core::Points3 nrm(3, static_cast<Eigen::Index>(nodes.size()));
  std::vector<Eigen::Vector2d> uv(nodes.size());
  const PlaneProjection plane = PlaneProjection::OrthogonalTo(problem.gravity);
  for (size_t i = 0; i < nodes.size(); ++i) {
    core::ThrowInputErrorUnless(nodes[i] >= 0 && nodes[i] < problem.nodes.positions.cols(),
                                "contact node index out of range");
    pos.col(static_cast<Eigen::Index>(i)) = problem.nodes.positions.col(nodes[i]);
    nrm.col(static_cast<Eigen::Index>(i)) = problem.nodes.normals.col(nodes[i]);
    uv[i] = plane.Project(pos.col(static_cast<Eigen::Index>(i)));
  }
  ContactQuality q;
  q.ssm = StaticStabilityMargin(uv, plane.Project(problem.center_of_mass));
  std::vector<double> mu(nodes.size(), problem.mu);
  if (!problem.node_mu.empty())
    for (size_t i = 0; i < nodes.size(); ++i)
      mu[i] = problem.node_mu[static_cast<size_t>(nodes[i])];
  q.hull = AnalyzeWrenchHull(PrimitiveWrenches(pos, nrm, problem.center_of_mass, mu,
                                               problem.cone_edges, ResolveTorqueScale(problem)));
  q.force_closure = q.hull.force_closure && q.hull.epsilon >= min_epsilon;
  return q;
}

Method ParseMethod(const std::string& text) {
  if (text == "ga") return Method::kGenetic;
  if (text == "random") return Method::kRandom;
  if (text == "exhaustive") return Method::kExhaustive;
  if (text == "exact") return Method::kExact;
  if (text == "auto") return Method::kAuto;
  throw core::InputError("unknown method '" + text +
                         "': use auto, ga, random, exhaustive or exact");
}

std::string ToString(Method method) {
  switch (method) {
    case Method::kGenetic:
      return "ga";
    case Method::kRandom:
      return "random";
    case Method::kExhaustive:
      return "exhaustive";
    case Method::kExact:
      return "exact";
    case Method::kAuto:
      return "auto";
  }
  return "?";
}

PlanResult PlanGrasp(const GraspProblem& problem, const PlannerParams& params) {
  const auto start = Clock::now();
  ValidatePlan(problem, params);
  Evaluator eval(problem, params.criterion, params.min_epsilon);
  Rng rng(params.seed);
  PlanResult result;
  result.torque_scale = eval.torque_scale();
  const Method method = ResolveMethod(params, eval.node_count());
  const SearchResult found = Search(method, eval, params, rng, start, result);
  const int n = problem.fingers;
  result.best = ToConfiguration(found.best, n);
  result.initial = ToConfiguration(found.initial, n);
  result.evaluations = eval.evaluations();
  result.closure_tests = eval.closure_tests();
  result.margin_tests = eval.margin_tests();
  CheckReturnedGrasp(eval, found.best, params, result);
  result.time_ms = Ms(start);
  return result;
}

bool IsStable(const PlanResult& plan) { return plan.force_closure && plan.best.ssm > 0; }

std::string NoStableGraspReason(const PlanResult& plan) {
  char buf[200];
  std::snprintf(buf, sizeof buf,
                "no stable grasp: the best force-closed contacts leave the centre of mass outside "
                "their support polygon (SSM %.2f mm)",
                1e3 * plan.best.ssm);
  return buf;
}

}  // namespace stablegrasp::grasp
