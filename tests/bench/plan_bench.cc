// Planning speed on a ~5,000-node closure, and GA against random search at equal evaluations.
// Run: build/tests/bench/plan_bench  (one thread; numbers go in the README).

#include <benchmark/benchmark.h>

#include <algorithm>
#include <map>
#include <string>
#include <vector>

#include "datasets/products.h"
#include "pipeline/plan_job.h"

namespace {

using namespace stablegrasp;

const grasp::GraspProblem& Problem(const std::string& product, double spacing) {
  static std::map<std::pair<std::string, double>, grasp::GraspProblem> cache;
  auto key = std::make_pair(product, spacing);
  if (!cache.count(key)) {
    pipeline::PlanJobParams params;
    params.nodes.spacing = spacing;
    cache[key] = pipeline::PreparePlanJob(datasets::MakeBuiltinProduct(product), params).problem;
  }
  return cache[key];
}

// The closure at 0.66 mm spacing has about 5,000 nodes.
void BM_PlanClosure(benchmark::State& state) {
  grasp::GraspProblem p = Problem("closure", 0.00066);
  p.fingers = static_cast<int>(state.range(0));
  int64_t evaluations = 0;
  uint64_t seed = 1;
  for (auto _ : state) {
    grasp::PlannerParams params;
    params.seed = seed++;
    const grasp::PlanResult r = grasp::PlanGrasp(p, params);
    evaluations += r.evaluations;
    benchmark::DoNotOptimize(r.best.ssm);
  }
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

}  // namespace

BENCHMARK_MAIN();
