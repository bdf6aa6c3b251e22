#include "evaluation/gates.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <set>

#include "core/error.h"
#include "datasets/json_io.h"

namespace stablegrasp::evaluation {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

/// The p-th percentile (0..100) of `v` by linear interpolation; v non-empty.
double Percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  const double at = p / 100 * static_cast<double>(v.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(at)), hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (at - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

bool Number(const json& j, const char* key) { return j.contains(key) && j[key].is_number(); }

const std::vector<std::string>& FixedNames() {
  static const std::vector<std::string> names = {"pose.recall",
                                                 "pose.visible_recall",
                                                 "pose.identification",
                                                 "pose.median_rotation_deg",
                                                 "pose.median_translation_mm",
                                                 "pose.mean_mssd_mm",
                                                 "grasps.holds_share",
                                                 "grasps.holds_first_pass_share",
                                                 "grasps.accessible_share",
                                                 "grasps.robust_share",
                                                 "grasps.median_ssm_kept",
                                                 "grasps.median_epsilon_at_truth",
                                                 "grasps.ssm_mm.p10",
                                                 "grasps.ssm_mm.p50",
                                                 "grasps.ssm_mm.p90",
                                                 "grasps.epsilon.p10",
                                                 "grasps.epsilon.p50",
                                                 "grasps.epsilon.p90",
                                                 "segmentation.matched_share",
                                                 "segmentation.mean_iou",
                                                 "segmentation.weighted_overlap",
                                                 "segmentation.over_segmentation_rate",
                                                 "segmentation.under_segmentation_rate",
                                                 "images.failed_share"};
  return names;
}

bool EndsWith(const std::string& s, const std::string& end) {
  return s.size() >= end.size() && s.compare(s.size() - end.size(), end.size(), end) == 0;
}

bool IsLatency(const std::string& name) {
  return name.rfind("latency.", 0) == 0 && name.size() > 12 &&
         (EndsWith(name, ".p50") || EndsWith(name, ".p90") || EndsWith(name, ".p99"));
}

std::string Format(double v) {
  char b[32];
  std::snprintf(b, sizeof(b), "%.4g", v);
  return b;
}

/// How far a metric may fall behind its baseline value `base` by default.
double DefaultTolerance(const std::string& name, double base) {
  if (IsLatency(name)) return 0.5 * std::abs(base) + 5;
  if (name.find("share") != std::string::npos || name == "pose.recall" ||
      name == "pose.identification" || name.rfind("segmentation.", 0) == 0)
    return 0.01;
  if (name.rfind("pose.", 0) == 0) return 0.25 * std::abs(base) + 0.05;
  return 0.1 * std::abs(base);
}

}  // namespace

bool IsKnownMetric(const std::string& name) {
  const auto& f = FixedNames();
  return std::find(f.begin(), f.end(), name) != f.end() || IsLatency(name);
}

int MetricDirection(const std::string& name) {
  if (IsLatency(name) || name == "images.failed_share" || name.rfind("pose.median_", 0) == 0 ||
      name == "pose.mean_mssd_mm" || EndsWith(name, "_segmentation_rate"))
    return -1;
  return IsKnownMetric(name) ? +1 : 0;
}

Metrics CollectMetrics(const std::string& results_dir, bool with_segmentation) {
  Metrics m;
  const fs::path dir(results_dir);
  if (fs::exists(dir / "evaluation.json")) {
    const json e = datasets::ReadJsonFile((dir / "evaluation.json").string());
    if (e.value("objects", 0) > 0) {
      if (Number(e, "recall")) m["pose.recall"] = e.at("recall");
      if (Number(e, "visible_recall")) m["pose.visible_recall"] = e.at("visible_recall");
      if (Number(e, "identification_accuracy"))
        m["pose.identification"] = e.at("identification_accuracy");
      if (Number(e, "median_rotation_deg"))
        m["pose.median_rotation_deg"] = e.at("median_rotation_deg");
      if (Number(e, "median_translation_mm"))
        m["pose.median_translation_mm"] = e.at("median_translation_mm");
      if (Number(e, "mean_mssd_mm")) m["pose.mean_mssd_mm"] = e.at("mean_mssd_mm");
    }
    if (e.contains("grasps") && e.at("grasps").value("ground_truth_objects", 0) > 0) {
      const json& g = e.at("grasps");
      const std::pair<const char*, const char*> keys[] = {
          {"grasps.holds_share", "holds_at_truth_share"},
          {"grasps.holds_first_pass_share", "holds_at_truth_first_pass_share"},
          {"grasps.accessible_share", "accessible_at_truth_share"},
          {"grasps.robust_share", "robust_share"},
          {"grasps.median_ssm_kept", "median_ssm_kept"},
          {"grasps.median_epsilon_at_truth", "median_epsilon_at_truth"}};
      for (const auto& [name, key] : keys)
        if (Number(g, key)) m[name] = g[key];
    }
  }
  if (with_segmentation && fs::exists(dir / "segmentation_evaluation.json")) {
    const json s = datasets::ReadJsonFile((dir / "segmentation_evaluation.json").string());
    if (s.value("segments", 0) > 0) {
      if (Number(s, "segment_recall")) m["segmentation.matched_share"] = s.at("segment_recall");
      if (Number(s, "mean_iou")) m["segmentation.mean_iou"] = s.at("mean_iou");
      for (const char* key :
           {"weighted_overlap", "over_segmentation_rate", "under_segmentation_rate"})
        if (Number(s, key)) m[std::string("segmentation.") + key] = s.at(key);
    }
  }
  // The scene JSONs: latencies, and the accepted grasps' planned quality.
  std::map<std::string, std::vector<double>> stages;
  std::vector<double> ssm, epsilon;
  int images = 0, failed = 0;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir / "scenes", ec)) {
    if (e.path().extension() != ".json" ||
        e.path().filename().string().find(".partial") != std::string::npos)
      continue;
    const json j = datasets::ReadJsonFile(e.path().string());
    ++images;
    if (!j.value("ok", false)) {
      ++failed;
      continue;
    }
    if (j.contains("timings_ms") && j.at("timings_ms").is_object())
      for (const auto& [stage, ms] : j.at("timings_ms").items())
        if (ms.is_number()) stages[stage].push_back(ms.get<double>());
    if (j.contains("objects"))
      for (const json& o : j.at("objects"))
        if (o.value("grasped", false)) {
          if (Number(o, "ssm")) ssm.push_back(1e3 * o.at("ssm").get<double>());
          if (Number(o, "epsilon")) epsilon.push_back(o.at("epsilon"));
        }
  }
  if (images > 0) m["images.failed_share"] = static_cast<double>(failed) / images;
  for (const auto& [stage, v] : stages)
    for (const int p : {50, 90, 99})
      m["latency." + stage + ".p" + std::to_string(p)] = Percentile(v, p);
  for (const int p : {10, 50, 90}) {
    if (!ssm.empty()) m["grasps.ssm_mm.p" + std::to_string(p)] = Percentile(ssm, p);
    if (!epsilon.empty()) m["grasps.epsilon.p" + std::to_string(p)] = Percentile(epsilon, p);
  }
  return m;
}

bool GateReport::passed() const {
  return std::all_of(gates.begin(), gates.end(), [](const Gate& g) { return g.passed; });
}

std::string GateReport::Table() const {
  std::string out;
  int failed = 0;
  for (const Gate& g : gates) {
    failed += g.passed ? 0 : 1;
    out += std::string(g.passed ? "  ok     " : "  FAILED ") + g.metric + " " + g.rule + ": " +
           (g.value ? Format(*g.value) : std::string("not measured")) + "\n";
  }
  return "gates: " + std::to_string(gates.size() - static_cast<size_t>(failed)) + " of " +
         std::to_string(gates.size()) + " passed" + (failed > 0 ? " -- REGRESSION" : "") + "\n" +
         out;
}

json GateReport::ToJson() const {
  json list = json::array();
  for (const Gate& g : gates)
    list.push_back({{"metric", g.metric},
                    {"rule", g.rule},
                    {"value", g.value ? json(*g.value) : json(nullptr)},
                    {"passed", g.passed}});
  return {{"passed", passed()}, {"gates", list}};
}

GateReport CheckGates(const Metrics& metrics, const json& thresholds,
                      const std::optional<Metrics>& baseline) {
  core::ThrowInputErrorUnless(thresholds.is_null() || thresholds.is_object(),
                              "the thresholds file must be a JSON object {\"metric\": {\"min\": "
                              "x}, ...}");
  GateReport report;
  std::map<std::string, double> tolerance;
  auto value = [&](const std::string& name) -> std::optional<double> {
    const auto it = metrics.find(name);
    return it == metrics.end() ? std::nullopt : std::optional<double>(it->second);
  };
  if (thresholds.is_object())
    for (const auto& [name, rules] : thresholds.items()) {
      if (!IsKnownMetric(name)) {
        std::string known;
        for (const std::string& n : FixedNames()) known += " " + n;
        throw core::InputError("the thresholds name metric '" + name +
                               "', which evaluate does not produce; known:" + known +
                               " latency.STAGE.p50|p90|p99");
      }
      core::ThrowInputErrorUnless(rules.is_object(),
                                  "threshold '" + name + "' must be an object like {\"min\": 0.9}");
      for (const auto& [rule, limit] : rules.items()) {
        core::ThrowInputErrorUnless(
            rule == "min" || rule == "max" || rule == "tolerance",
            "threshold '" + name + "': unknown rule '" + rule + "' (min, max or tolerance)");
        core::ThrowInputErrorUnless(limit.is_number(),
                                    "threshold '" + name + "." + rule + "' must be a number");
        const double x = limit.get<double>();
        if (rule == "tolerance") {
          core::ThrowInputErrorUnless(x >= 0, "threshold '" + name + ".tolerance' must be >= 0");
          tolerance[name] = x;
          continue;
        }
        Gate g;
        g.metric = name;
        g.rule = (rule == "min" ? ">= " : "<= ") + Format(x);
        g.value = value(name);
        g.passed = g.value && (rule == "min" ? *g.value >= x : *g.value <= x);
        report.gates.push_back(g);
      }
    }
  if (baseline)
    for (const auto& [name, base] : *baseline) {
      const int dir = MetricDirection(name);
      if (dir == 0) continue;
      const auto v = value(name);
      if (!v) {
        report.gates.push_back({name, "vs baseline " + Format(base), std::nullopt, false});
        continue;
      }
      const auto t = tolerance.find(name);
      const double tol = t != tolerance.end() ? t->second : DefaultTolerance(name, base);
      Gate g;
      g.metric = name;
      g.rule = "vs baseline " + Format(base) + (dir > 0 ? " - " : " + ") + Format(tol);
      g.value = v;
      g.passed = dir > 0 ? *v >= base - tol - 1e-12 : *v <= base + tol + 1e-12;
      report.gates.push_back(g);
    }
  return report;
}

Metrics MetricsFromEvaluation(const json& evaluation) {
  core::ThrowInputErrorUnless(evaluation.is_object() && evaluation.contains("metrics") &&
                                  evaluation.at("metrics").is_object(),
                              "the baseline has no \"metrics\": give an evaluation.json that "
                              "`stablegrasp evaluate` wrote");
  Metrics m;
  for (const auto& [name, v] : evaluation.at("metrics").items())
    if (v.is_number()) m[name] = v.get<double>();
  return m;
}

}  // namespace stablegrasp::evaluation
