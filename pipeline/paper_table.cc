#include "pipeline/paper_table.h"

#include <cstdio>

#include "simulation/products.h"
#include "pipeline/plan_job.h"

namespace stablegrasp::pipeline {

std::vector<PaperTableRow> MakePaperTable(uint64_t seed, double spacing) {
  std::vector<PaperTableRow> rows;
  for (const std::string product : {"closure", "irregular-1", "irregular-2"}) {
    PlanJobParams params;
    params.product = product;
    params.nodes.spacing = spacing;
    params.nodes.seed = seed;
    params.planner.seed = seed;
    PlanJobResult job = PreparePlanJob(simulation::MakeBuiltinProduct(product), params);
    for (int fingers = 3; fingers <= 5; ++fingers) {
      job.problem.fingers = fingers;
      const grasp::PlanResult plan = grasp::PlanGrasp(job.problem, params.planner);
      rows.push_back({product, fingers, job.problem.nodes.size(), plan.initial.ssm, plan.best.ssm,
                      plan.hull.epsilon, plan.force_closure, plan.time_ms});
    }
  }
  return rows;
}

std::string FormatPaperTable(const std::vector<PaperTableRow>& rows) {
  std::string out =
      "product       fingers  nodes  initial SSM [mm]  final SSM [mm]  epsilon  closure  time "
      "[ms]\n";
  char line[200];
  for (const auto& r : rows) {
    std::snprintf(line, sizeof(line), "%-12s  %7d  %5d  %16.2f  %14.2f  %7.4f  %-7s  %9.1f\n",
                  r.product.c_str(), r.fingers, r.nodes, 1e3 * r.initial_ssm, 1e3 * r.final_ssm,
                  r.epsilon, r.force_closure ? "yes" : "NO", r.time_ms);
    out += line;
  }
  return out;
}

}  // namespace stablegrasp::pipeline
