// `stablegrasp evaluate`: a localize, run or segment output against the dataset's ground truth,
// with the gates of a thresholds file or a baseline evaluation.

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>

#include "core/error.h"
#include "datasets/json_io.h"
#include "pipeline/batch.h"
#include "pipeline/cli/command.h"
#include "evaluation/gates.h"
#include "evaluation/grasps.h"
#include "evaluation/poses.h"
#include "evaluation/segmentation.h"
#include "pipeline/localize.h"

namespace stablegrasp::cli {
namespace {

namespace fs = std::filesystem;

struct EvaluateOptions {
  std::string dataset, results, split = "test", baseline, thresholds, scene_kinds;
};

/// Refuses results of another dataset before anything is scored.
void CheckSameDataset(const EvaluateOptions& o) {
  const fs::path results_summary = fs::path(o.results) / "summary.json";
  if (!fs::exists(results_summary)) return;
  const nlohmann::json s = datasets::ReadJsonFile(results_summary.string());
  const std::string fp = s.value("fingerprint", std::string());
  const size_t at = fp.rfind(" dataset ");
  if (at == std::string::npos || fp.compare(at + 9, 6, "scene-") == 0) return;
  const std::string id = pipeline::DatasetId(o.dataset, o.split);
  if (fp.substr(at + 9) != id)
    throw core::InputError("'" + o.results + "' holds results of another dataset than '" +
                           o.dataset + "' (dataset id " + fp.substr(at + 9) + ", not " + id + ")");
}

/// The gates' inputs, read first: a bad thresholds or baseline file fails before the work.
struct GateInputs {
  nlohmann::json thresholds;
  std::optional<evaluation::Metrics> baseline;
};
GateInputs ReadGateInputs(const EvaluateOptions& o) {
  GateInputs g;
  try {
    if (!o.thresholds.empty()) g.thresholds = datasets::ReadJsonFile(o.thresholds);
    evaluation::CheckGates({}, g.thresholds, std::nullopt);  // names and rules valid
  } catch (const core::InputError& e) {
    throw core::InputError(std::string("--thresholds: ") + e.what());
  }
  try {
    if (!o.baseline.empty())
      g.baseline = evaluation::MetricsFromEvaluation(datasets::ReadJsonFile(o.baseline));
  } catch (const core::InputError& e) {
    throw core::InputError(std::string("--baseline: ") + e.what());
  }
  return g;
}

/// Prints the tables of what can be scored (poses and grasps where the dataset has models,
/// segmentation where the results have labels); whether segmentation was scored.
bool PrintScores(const EvaluateOptions& o) {
  bool any = false, segmentation = false;
  if (fs::is_directory(fs::path(o.dataset) / "models")) {
    std::cout << evaluation::EvaluatePoses(o.dataset, o.results, o.split).table;
    // The grasps of a `run` folder, where its fingertips land on the true scene.
    std::cout << evaluation::EvaluateGrasps(o.dataset, o.results, o.split).table;
    any = true;
  }
  if (fs::is_directory(fs::path(o.results) / "labels")) {
    const auto s = evaluation::EvaluateSegmentation(o.dataset, o.results, o.split, o.scene_kinds);
    if (s.images > 0 || s.missing > 0) std::cout << s.table, any = segmentation = true;
  }
  if (!any)
    throw core::InputError("nothing to evaluate: '" + o.dataset +
                           "' has no models/ for poses and '" + o.results +
                           "' no labels/ to score against labelled segments");
  return segmentation;
}

int RunEvaluate(const EvaluateOptions& o) {
  CheckSameDataset(o);
  const GateInputs inputs = ReadGateInputs(o);
  const bool segmentation = PrintScores(o);
  // Flat metrics (latency percentiles, SSM and epsilon distributions among them) and the
  // gates, into evaluation.json.
  const evaluation::Metrics metrics = evaluation::CollectMetrics(o.results, segmentation);
  const evaluation::GateReport gates =
      evaluation::CheckGates(metrics, inputs.thresholds, inputs.baseline);
  const fs::path file = fs::path(o.results) / "evaluation.json";
  nlohmann::json ev =
      fs::exists(file) ? datasets::ReadJsonFile(file.string()) : nlohmann::json::object();
  ev["metrics"] = metrics;
  ev["gates"] = gates.ToJson();
  datasets::WriteJsonFile(file.string(), ev);
  auto metric = [&](const char* name) {
    const auto it = metrics.find(name);
    return it == metrics.end() ? std::string("-") : std::to_string(it->second).substr(0, 7);
  };
  std::printf("latency per image (ms): total p50 %s, p90 %s, p99 %s; %zu metrics in %s\n",
              metric("latency.total.p50").c_str(), metric("latency.total.p90").c_str(),
              metric("latency.total.p99").c_str(), metrics.size(), file.string().c_str());
  if (!gates.gates.empty()) std::cout << gates.Table();
  return gates.passed() ? kExitOk : kExitNoGrasp;
}

}  // namespace

Command AddEvaluate(CLI::App& app) {
  auto o = std::make_shared<EvaluateOptions>();
  auto* evaluate = app.add_subcommand(
      "evaluate",
      "Against ground truth: pose metrics (ADD, ADD-S, MSSD, recall, identification) where the "
      "dataset has poses and models, grasps where the results come from `run` (fingertips landed "
      "on the true scene), segmentation where it has labelled segments");
  evaluate->footer(kExitCodes);
  evaluate->add_option("--dataset", o->dataset, "Dataset with ground truth")->required();
  evaluate->add_option("--results", o->results, "Output folder of localize, run or segment")
      ->required();
  evaluate->add_option("--split", o->split, "Dataset split")->capture_default_str();
  evaluate->add_option("--scene-kinds", o->scene_kinds,
                       "JSON {\"kind\": [scene ids or \"first-last\" ranges]}: segmentation scores "
                       "per kind of scene [default: from the dataset's dataset_info.json]");
  evaluate->add_option("--baseline", o->baseline,
                       "An earlier evaluation.json: exit 1 when a metric falls behind it by more "
                       "than its tolerance");
  evaluate->add_option(
      "--thresholds", o->thresholds,
      "JSON {\"metric\": {\"min\": x, \"max\": y, \"tolerance\": t}}: exit 1 when a "
      "limit is crossed (tests/regression/thresholds.json is an example)");
  return {evaluate, [o] { return RunEvaluate(*o); }};
}

}  // namespace stablegrasp::cli
