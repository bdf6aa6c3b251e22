// `stablegrasp plan`: a 3-5 finger grasp on a CAD mesh or a built-in product (the paper's GA).

#include <cstdio>
#include <iostream>
#include <optional>

#include "core/error.h"
#include "datasets/json_io.h"
#include "pipeline/cli/command.h"
#include "pipeline/figures.h"
#include "pipeline/grasp_json.h"
#include "pipeline/plan_job.h"
#include "simulation/products.h"

namespace stablegrasp::cli {
namespace {

struct PlanOptions {
  std::string mesh, product, unit = "mm", nodes = "resample", method = "auto", closure = "wrench";
  std::optional<double> spacing, mass;
  double density = 1000;
  int fingers = 3, cone_edges = 8, population = 300;
  double mu = 0.5, max_span = 0.20, min_spacing = 0.005;
  std::vector<double> gravity{0, 0, -1};
  int64_t evaluations = 0;
  uint64_t seed = 1;
  std::string out, figure, wrench_figure;
  bool quiet = false;
};

pipeline::PlanJobParams JobParams(const PlanOptions& o) {
  pipeline::PlanJobParams params;
  params.mesh_path = o.mesh;
  params.product = o.product;
  params.unit = datasets::ParseLengthUnit(o.unit);
  const double metres = datasets::MetresPerUnit(params.unit);
  params.nodes.mode =
      o.nodes == "vertices" ? geometry::NodeMode::kVertices : geometry::NodeMode::kResample;
  // --spacing is in the mesh unit; the default is 1.5 mm whatever the unit.
  params.nodes.spacing = o.spacing ? *o.spacing * metres : 0.0015;
  params.nodes.seed = o.seed;
  params.problem.fingers = o.fingers;
  params.problem.mu = o.mu;
  params.problem.cone_edges = o.cone_edges;
  params.problem.hand.max_span = o.max_span;
  params.problem.hand.min_spacing = o.min_spacing;
  params.problem.gravity = Eigen::Vector3d(o.gravity[0], o.gravity[1], o.gravity[2]);
  params.mass = o.mass;
  params.density = o.density;
  params.planner.method = grasp::ParseMethod(o.method);
  params.planner.criterion = o.closure == "eq2" ? grasp::ClosureCriterion::kProjectedCones
                                                : grasp::ClosureCriterion::kWrench;
  params.planner.seed = o.seed;
  params.planner.population = o.population;
  params.planner.max_evaluations = o.evaluations;
  if (params.planner.method == grasp::Method::kRandom && o.evaluations == 0)
    throw core::InputError("--method random needs --evaluations N");
  return params;
}

/// The grasp JSON of a plan job, with the mesh it was planned on and whether it is stable.
nlohmann::json PlanJson(const PlanOptions& o, const pipeline::PlanJobParams& params,
                        const pipeline::PlanJobResult& job) {
  nlohmann::json j = pipeline::GraspToJson(job.problem, job.plan, params.planner);
  j["mesh"] = {{"source", o.product.empty() ? o.mesh : "product:" + o.product},
               {"unit", o.unit},
               {"topology", job.topology.Describe()},
               {"volume", job.mass_properties.volume},
               {"center_of_mass_source", job.center_of_mass_source},
               {"node_mode", o.nodes},
               {"node_spacing", params.nodes.mode == geometry::NodeMode::kResample
                                    ? nlohmann::json(params.nodes.spacing)
                                    : nlohmann::json(nullptr)}};
  j["warnings"] = job.warnings;
  // Force closed with the centre of mass outside the fingertips' support polygon (SSM <= 0) is
  // no stable grasp (what run refuses too): said so, and exit 1 like no force closure.
  const bool stable = grasp::IsStable(job.plan);
  j["stable"] = stable;
  if (job.plan.force_closure && !stable) j["reason"] = grasp::NoStableGraspReason(job.plan);
  return j;
}

void PrintPlan(const PlanOptions& o, const pipeline::PlanJobResult& job, const nlohmann::json& j) {
  const auto& p = job.plan;
  const bool stable = j["stable"].get<bool>();
  std::printf("%s: %d fingers on %d nodes, method %s, seed %llu\n",
              o.product.empty() ? o.mesh.c_str() : o.product.c_str(), o.fingers,
              job.problem.nodes.size(), o.method.c_str(), static_cast<unsigned long long>(o.seed));
  std::printf("  SSM %.3f mm (initial random %.3f mm), epsilon %.5f, force closure %s, stable %s\n",
              1e3 * p.best.ssm, 1e3 * p.initial.ssm, p.hull.epsilon, p.force_closure ? "yes" : "NO",
              stable ? "yes" : "NO");
  if (p.forces.feasible)
    std::printf("  mass %.4f kg, largest finger normal force %.3f N\n", job.problem.mass,
                p.forces.max_normal_force);
  std::printf(
      "  %lld evaluations, %d generations, %.1f ms (search %.1f, bound %.1f, hull %.1f)%s\n",
      static_cast<long long>(p.evaluations), p.generations, p.time_ms, p.times.search,
      p.times.bound, p.times.hull,
      p.proven_optimal ? ", proven optimal"
      : p.fallback_ga  ? ", NOT proven optimal (the bound gave up; the full GA ran too)"
                       : "");
  if (!stable) std::printf("  reason: %s\n", j["reason"].get<std::string>().c_str());
  for (const auto* f : {&o.out, &o.figure, &o.wrench_figure})
    if (!f->empty()) std::printf("  wrote %s\n", f->c_str());
}

int RunPlan(const PlanOptions& o) {
  if (o.mesh.empty() == o.product.empty()) {  // a usage error, like a missing option
    std::cerr
        << "error: plan needs exactly one of --mesh FILE or --product NAME (see plan --help)\n";
    return kExitUsage;
  }
  const pipeline::PlanJobParams params = JobParams(o);
  const pipeline::PlanJobResult job = pipeline::RunPlanJob(params);
  for (const auto& w : job.warnings) std::cerr << "warning: " << w << "\n";
  const nlohmann::json j = PlanJson(o, params, job);
  if (!o.out.empty()) datasets::WriteJsonFile(o.out, j);
  if (!o.figure.empty()) pipeline::DrawTopView(job.problem, job.plan, o.figure);
  if (!o.wrench_figure.empty()) pipeline::DrawWrenchSpace(job.problem, job.plan, o.wrench_figure);
  if (!o.quiet && o.out != "-") PrintPlan(o, job, j);
  return j["stable"].get<bool>() ? kExitOk : kExitNoGrasp;
}

void AddObjectOptions(CLI::App* plan, PlanOptions& o) {
  auto* mesh_opt =
      plan->add_option("--mesh", o.mesh, "CAD file: STL, OBJ, PLY, OFF (anything Assimp reads)");
  auto* product_opt = plan->add_option("--product", o.product, "Built-in product instead of a file")
                          ->check(CLI::IsMember(simulation::BuiltinProductNames()));
  mesh_opt->excludes(product_opt);
  plan->add_option("--unit", o.unit, "Length unit of the CAD file")
      ->check(CLI::IsMember({"mm", "m"}))
      ->capture_default_str();
  plan->add_option("--nodes", o.nodes, "Surface nodes: mesh vertices, or Poisson-disk resampling")
      ->check(CLI::IsMember({"vertices", "resample"}))
      ->capture_default_str();
  plan->add_option("--spacing", o.spacing,
                   "Resampling distance, in the mesh unit [default: 1.5 mm]");
  plan->add_option("--fingers", o.fingers, "Number of fingertips")
      ->check(CLI::Range(3, 5))
      ->capture_default_str();
  plan->add_option("--mu", o.mu, "Coulomb friction coefficient (> 0)")->capture_default_str();
  plan->add_option("--cone-edges", o.cone_edges, "Edges of the linearised friction cones")
      ->check(CLI::Range(3, 64))
      ->capture_default_str();
}

void AddSearchOptions(CLI::App* plan, PlanOptions& o) {
  plan->add_option("--method", o.method,
                   "Search: auto (exact with a short proof budget, the full GA as well when that "
                   "gives up), the GA, random search, exhaustive enumeration, or exact (a short "
                   "GA, then branch and bound to the proven optimum)")
      ->check(CLI::IsMember({"auto", "ga", "random", "exhaustive", "exact"}))
      ->capture_default_str();
  plan->add_option(
          "--closure", o.closure,
          "Force-closure constraint of the search: Eq. 1 wrench test, or the paper's Eq. 2")
      ->check(CLI::IsMember({"wrench", "eq2"}))
      ->capture_default_str();
  plan->add_option("--evaluations", o.evaluations,
                   "Fitness-evaluation budget (0: until the GA converges)")
      ->capture_default_str();
  plan->add_option("--population", o.population, "GA population size")->capture_default_str();
  plan->add_option("--seed", o.seed, "Random seed (node resampling and search)")
      ->capture_default_str();
}

void AddPhysicsAndOutputOptions(CLI::App* plan, PlanOptions& o) {
  plan->add_option("--mass", o.mass, "Object mass in kg [default: volume x density]");
  plan->add_option("--density", o.density, "Density in kg/m^3, when no --mass is given")
      ->capture_default_str();
  plan->add_option("--gravity", o.gravity, "Gravity direction in the mesh frame")
      ->expected(3)
      ->capture_default_str();
  plan->add_option("--max-span", o.max_span, "Largest fingertip distance, m")
      ->capture_default_str();
  plan->add_option("--min-spacing", o.min_spacing, "Smallest fingertip distance, m")
      ->capture_default_str();
  plan->add_option("--out", o.out, "Grasp JSON to write ('-' for standard output)");
  plan->add_option("--figure", o.figure, "Top-view PNG (paper Fig. 5)");
  plan->add_option("--wrench-figure", o.wrench_figure, "Wrench-space PNG (paper Fig. 6)");
  plan->add_flag("--quiet", o.quiet, "No summary on standard output");
}

}  // namespace

Command AddPlan(CLI::App& app) {
  auto o = std::make_shared<PlanOptions>();
  auto* plan = app.add_subcommand("plan", "Plan a 3-5 finger grasp on a CAD mesh (paper's GA)");
  plan->footer(kExitCodes);
  AddObjectOptions(plan, *o);
  AddSearchOptions(plan, *o);
  AddPhysicsAndOutputOptions(plan, *o);
  return {plan, [o] { return RunPlan(*o); }};
}

}  // namespace stablegrasp::cli
