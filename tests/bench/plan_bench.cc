// Planning speed on a ~5,000-node closure, and GA against random search at equal evaluations.
// Run: build/tests/bench/plan_bench  (one thread; numbers go in the README).

#include <benchmark/benchmark.h>

#include <algorithm>
#include <map>
#include <string>
#include <vector>

#include "core/random.h"
#include "simulation/products.h"
#include "grasp/force_closure.h"
#include "grasp/friction_cone.h"
#include "grasp/wrench_hull.h"
#include "pipeline/plan_job.h"
#include "tests/grasp/reference.h"

namespace {

using namespace stablegrasp;

const grasp::GraspProblem& Problem(const std::string& product, double spacing) {
  static std::map<std::pair<std::string, double>, grasp::GraspProblem> cache;
  auto key = std::make_pair(product, spacing);
  if (!cache.count(key)) {
    pipeline::PlanJobParams params;
    params.nodes.spacing = spacing;
    cache[key] = pipeline::PreparePlanJob(simulation::MakeBuiltinProduct(product), params).problem;
  }
  return cache[key];
}

// The closure at 0.66 mm spacing has about 5,000 nodes.
void BM_PlanClosure(benchmark::State& state) {
  grasp::GraspProblem p = Problem("closure", 0.00066);
  p.fingers = static_cast<int>(state.range(0));
  int64_t evaluations = 0, closure_tests = 0;
  uint64_t seed = 1;
  for (auto _ : state) {
    grasp::PlannerParams params;
    params.seed = seed++;
    const grasp::PlanResult r = grasp::PlanGrasp(p, params);
    evaluations += r.evaluations;
    closure_tests += r.closure_tests;
    benchmark::DoNotOptimize(r.best.ssm);
  }
  // The lazy closure's saving: closure tests actually run per fitness evaluation.
  state.counters["closure_tests_per_eval"] =
      static_cast<double>(closure_tests) / static_cast<double>(std::max<int64_t>(evaluations, 1));
  state.counters["nodes"] = p.nodes.size();
  state.counters["evals_per_s"] =
      benchmark::Counter(static_cast<double>(evaluations), benchmark::Counter::kIsRate);
  state.counters["evals_per_plan"] =
      static_cast<double>(evaluations) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_PlanClosure)
    ->Arg(3)
    ->Arg(4)
    ->Arg(5)
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);

// Median over seeds of SSM(GA) / SSM(random search with the GA's evaluation count).
void BM_GaVsRandom(benchmark::State& state) {
  const char* products[] = {"closure", "irregular-1", "irregular-2"};
  grasp::GraspProblem p = Problem(products[state.range(0)], 0.0015);
  p.fingers = static_cast<int>(state.range(1));
  std::vector<double> ratios;
  for (auto _ : state) {
    ratios.clear();
    for (uint64_t seed = 1; seed <= 9; ++seed) {
      grasp::PlannerParams ga;
      ga.seed = seed;
      const grasp::PlanResult g = grasp::PlanGrasp(p, ga);
      grasp::PlannerParams rs;
      rs.method = grasp::Method::kRandom;
      rs.seed = seed;
      rs.max_evaluations = g.evaluations;
      const grasp::PlanResult r = grasp::PlanGrasp(p, rs);
      ratios.push_back(r.best.ssm > 0 ? g.best.ssm / r.best.ssm : 0.0);
    }
  }
  std::nth_element(ratios.begin(), ratios.begin() + 4, ratios.end());
  state.SetLabel(products[state.range(0)]);
  state.counters["median_ssm_ratio"] = ratios[4];
}
BENCHMARK(BM_GaVsRandom)
    ->ArgsProduct({{0, 1, 2}, {3, 5}})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

// The proven optimum (a short GA, then branch and bound) and plan's default (auto: the same with
// a short proof budget, the full GA as well when it gives up) on the ~5,000-node closure and on
// irregular-1 at 0.5 mm (7,857 nodes, where 4 and 5 fingers' proofs give up), five repetitions
// of one plan with seeds 1, 2, ...; Args: fingers, method (0 exact, 1 auto), part (0 closure,
// 1 irregular-1). Counters: where the time went.
void BM_PlanExact(benchmark::State& state) {
  const bool irregular = state.range(2) == 1;
  grasp::GraspProblem p = irregular ? Problem("irregular-1", 0.0005) : Problem("closure", 0.00066);
  p.fingers = static_cast<int>(state.range(0));
  const bool automatic = state.range(1) == 1;
  int proven = 0, runs = 0;
  // One plan per repetition, each its own seed: 1, 2, ... per benchmark.
  static std::map<std::vector<int64_t>, uint64_t> next_seed;
  const uint64_t seed = ++next_seed[{state.range(0), state.range(1), state.range(2)}];
  double ssm = 0;
  grasp::PlanResult::Times times;
  for (auto _ : state) {
    grasp::PlannerParams params;
    params.method = automatic ? grasp::Method::kAuto : grasp::Method::kExact;
    params.seed = seed;
    const grasp::PlanResult r = grasp::PlanGrasp(p, params);
    proven += r.proven_optimal ? 1 : 0;
    times.search += r.times.search, times.bound += r.times.bound, times.hull += r.times.hull;
    ++runs;
    ssm = r.best.ssm;
    benchmark::DoNotOptimize(r.best.ssm);
  }
  state.SetLabel(std::string(automatic ? "auto " : "exact ") + (irregular ? "irregular-1" : "closure"));
  state.counters["proven_share"] = static_cast<double>(proven) / runs;
  state.counters["ga_ms"] = times.search / runs;
  state.counters["bound_ms"] = times.bound / runs;
  state.counters["hull_ms"] = times.hull / runs;
  state.counters["ssm_mm"] = 1e3 * ssm;
}
BENCHMARK(BM_PlanExact)
    ->ArgsProduct({{3, 4, 5}, {0, 1}, {0, 1}})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);

// The in-loop closure test against GLPK on the same LP (max t, W l = 0, sum l = 1, l >= t): 200
// random 3-contact grasps on a sphere, 8 cone edges (24 primitive wrenches). Arg 0: ours, 1: GLPK.
/// `count` random grasps of `contacts` contacts on a 20 mm sphere (mu 0.5, 8 cone edges).
std::vector<grasp::Wrenches> RandomSphereGrasps(int count, int contacts, uint64_t seed) {
  core::Rng rng(seed);
  std::vector<grasp::Wrenches> grasps;
  for (int g = 0; g < count; ++g) {
    core::Points3 pos(3, contacts), nrm(3, contacts);
    for (int i = 0; i < contacts; ++i) {
      Eigen::Vector3d n(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1));
      n.normalize();
      pos.col(i) = 0.02 * n;
      nrm.col(i) = n;
    }
    grasps.push_back(grasp::PrimitiveWrenches(pos, nrm, Eigen::Vector3d::Zero(), 0.5, 8, 50.0));
  }
  return grasps;
}

void BM_ClosureLp(benchmark::State& state) {
  const std::vector<grasp::Wrenches> grasps = RandomSphereGrasps(200, 3, 5);
  size_t k = 0;
  int closed = 0;
  for (auto _ : state) {
    const grasp::Wrenches& w = grasps[k++ % grasps.size()];
    const bool c = state.range(0) == 0 ? grasp::TestForceClosure(w).force_closure
                                       : testing::ReferenceForceClosure(w);
    closed += c ? 1 : 0;
    benchmark::DoNotOptimize(c);
  }
  state.counters["closed_share"] = static_cast<double>(closed) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_ClosureLp)->Arg(0)->Arg(1);

// The final 6-D wrench hull (qhull) and its epsilon on the same kind of grasps, 3 and 5 contacts.
void BM_WrenchHull(benchmark::State& state) {
  const std::vector<grasp::Wrenches> grasps =
      RandomSphereGrasps(100, static_cast<int>(state.range(0)), 6);
  size_t k = 0;
  for (auto _ : state)
    benchmark::DoNotOptimize(grasp::AnalyzeWrenchHull(grasps[k++ % grasps.size()]).epsilon);
}
BENCHMARK(BM_WrenchHull)->Arg(3)->Arg(5);

}  // namespace

BENCHMARK_MAIN();
