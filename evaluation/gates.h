#pragma once
/// @file Regression gates for `stablegrasp evaluate`: the evaluation as flat, named metrics, checked
/// against thresholds (a checked-in file) and against a baseline evaluation within tolerances.

#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace stablegrasp::evaluation {

using Metrics = std::map<std::string, double>;

/// The metrics of an evaluated results folder: from results_dir/evaluation.json (poses:
/// pose.recall, pose.identification, pose.median_rotation_deg, pose.median_translation_mm,
/// pose.mean_mssd_mm; grasps at the truth: grasps.holds_share, grasps.holds_first_pass_share,
/// grasps.accessible_share, grasps.robust_share, grasps.median_ssm_kept,
/// grasps.median_epsilon_at_truth), from results_dir/segmentation_evaluation.json when
/// `with_segmentation` (segmentation.matched_share, segmentation.mean_iou), and from the scene
/// JSONs: accepted grasps' planned SSM and epsilon (grasps.ssm_mm.p10/p50/p90,
/// grasps.epsilon.p10/p50/p90), per-stage latency percentiles (latency.STAGE.p50/p90/p99, ms,
/// over the images that got through) and images.failed_share. Only what was measured is there.
Metrics CollectMetrics(const std::string& results_dir, bool with_segmentation);

/// Whether `name` is a metric CollectMetrics can produce (latency stages by pattern).
bool IsKnownMetric(const std::string& name);
/// +1 when higher is better, -1 when lower is, 0 for neither.
int MetricDirection(const std::string& name);

struct Gate {
  std::string metric;
  std::string rule;  ///< ">= 0.95", "<= 1500", "vs baseline 0.97 - 0.01", ...
  std::optional<double> value;  ///< Nothing when the results do not measure it.
  bool passed{false};
};

struct GateReport {
  std::vector<Gate> gates;
  bool passed() const;
  std::string Table() const;  ///< For the screen: one line a gate, the failed ones marked.
  nlohmann::json ToJson() const;
};

/// Checks `metrics` against `thresholds` ({"metric": {"min": x, "max": y, "tolerance": t}, ...}:
/// min/max are absolute limits; tolerance how far a metric may fall behind the baseline in its
/// bad direction) and, with `baseline` (an earlier evaluation's metrics), every metric both have
/// and that has a direction, within its tolerance (the thresholds file's, else the default:
/// 0.01 for shares, 25 % + 0.05 for pose errors, 10 % for SSM and epsilon, 50 % + 5 ms for
/// latencies). A threshold on a metric the results do not measure fails.
/// @throws core::InputError for a thresholds file naming an unknown metric or rule, or a
/// non-numeric limit.
GateReport CheckGates(const Metrics& metrics, const nlohmann::json& thresholds,
                      const std::optional<Metrics>& baseline);

/// The metrics of an evaluation.json written by evaluate (its "metrics").
/// @throws core::InputError when it has none.
Metrics MetricsFromEvaluation(const nlohmann::json& evaluation);

}  // namespace stablegrasp::evaluation
