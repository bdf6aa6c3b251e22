#include "pipeline/run.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/error.h"
#include "core/process.h"
#include "datasets/bop.h"
#include "datasets/json_io.h"
#include "evaluation/pose_errors.h"
#include "geometry/mass_properties.h"
#include "pipeline/batch.h"
#include "pipeline/calibration_io.h"
#include "pipeline/localize.h"
#include "pipeline/run_stages.h"

namespace stablegrasp::pipeline {
namespace {

namespace fs = std::filesystem;
using core::Clock;
using nlohmann::json;
constexpr auto Ms = core::MillisecondsSince;

/// An object's outcome from its scene JSON (as GraspObject wrote it), for the summary.
ObjectOutcome OutcomeFromJson(const std::string& scene, int index, const json& o) {
  ObjectOutcome out;
  out.scene = scene;
  out.index = index;
  out.registered = o.value("found", false);
  out.model_free = o.value("model_free", false);
  out.model = out.registered   ? o.value("best_model", std::string("unknown"))
              : out.model_free ? std::string("model-free")
                               : std::string("unknown");
  out.grasped = o.value("grasped", false);
  out.ssm = datasets::NumberOr(o, "ssm", 0);
  out.epsilon = datasets::NumberOr(o, "epsilon", 0);
  if (o.contains("accessibility")) {
    out.nodes = datasets::IntOr(o.at("accessibility"), "nodes", 0);
    out.accessible = datasets::IntOr(o.at("accessibility"), "reachable", 0);
  }
  if (o.contains("timings_ms")) out.time_ms = datasets::NumberOr(o.at("timings_ms"), "total", 0);
  out.pick_pass = datasets::IntOr(o, "pick_pass", 0);
  if (o.contains("pose_error")) {
    out.rotation_error_deg = datasets::NumberOr(o.at("pose_error"), "rotation_deg", 0);
    out.translation_error_mm = datasets::NumberOr(o.at("pose_error"), "translation_mm", 0);
  }
  if (o.contains("at_truth")) out.at_truth = evaluation::GraspAtTruthFromJson(o.at("at_truth"));
  out.reason = o.value("grasp_reason", std::string());
  return out;
}

/// The images of a run: a dataset's (every scene of the split, or its targets) or one scene's;
/// the models folder, by default the dataset's.
struct RunInput {
  datasets::BopImageList images;
  std::string models_dir;
};
RunInput InputOf(const RunParams& p) {
  core::ThrowInputErrorUnless(!p.out_dir.empty(), "--out is required");
  core::ThrowInputErrorUnless(p.dataset_dir.empty() != p.scene_dir.empty(),
                              "give either --dataset or --scene");
  core::ThrowInputErrorUnless(p.fingers >= 3 && p.fingers <= 5, "--fingers must be 3, 4 or 5");
  RunInput in{{}, p.models_dir};
  if (!p.dataset_dir.empty()) {
    in.images = datasets::ListBopImages(p.dataset_dir, p.split, p.localize.targets);
    if (in.models_dir.empty()) in.models_dir = (fs::path(p.dataset_dir) / "models").string();
    return in;
  }
  core::ThrowInputErrorUnless(fs::is_directory(p.scene_dir),
                              "scene folder '" + p.scene_dir + "' does not exist");
  in.images = datasets::ListSceneImages(p.scene_dir);
  if (in.models_dir.empty())
    in.models_dir =
        (fs::path(p.scene_dir).lexically_normal().parent_path().parent_path() / "models").string();
  return in;
}

/// The cell frame's parameters: the localize options', the tag detector, a calibration file.
CellFrameParams FrameOf(const RunParams& p) {
  CellFrameParams frame = p.localize.frame;
  frame.detector = p.detector;
  if (!p.calibration.empty()) {
    frame.calibration = ReadCalibration(p.calibration);
    frame.calibration_path = p.calibration;
  }
  return frame;
}

registration::LoadedModels LoadWithWarnings(const std::string& models_dir) {
  registration::LoadedModels models = registration::LoadModels(models_dir);
  for (const std::string& w : models.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  return models;
}

}  // namespace

RunModels::RunModels(registration::LoadedModels models, const RunParams& p)
    : loaded(std::move(models)),
      library(loaded.prepared, 0.0015, loaded.ids, p.localize.cache_dir),
      planning(loaded.prepared.size()) {
  for (size_t i = 0; i < loaded.prepared.size(); ++i) {
    const auto& mesh = loaded.prepared[i].model.mesh;
    planning[i].center_of_mass_O = loaded.prepared[i].center_of_mass;
    planning[i].mass = p.density * std::abs(geometry::ComputeMassProperties(mesh).volume);
    if (p.footprint)
      planning[i].footprint =
          grasp::ComputeFootprint(library.model(static_cast<int>(i)).samples, FootprintFor(p));
    const int id = loaded.ids[i];
    truth.scene[id] = {&mesh, loaded.prepared[i].center_of_mass};
    truth.poses[id] = {evaluation::PoseErrorPoints(mesh), loaded.prepared[i].model.symmetry,
                       library.model(static_cast<int>(i)).diameter};
  }
}

RunSummary RunPipeline(const RunParams& p, const BatchParams& batch_params) {
  const auto start = Clock::now();
  const RunInput input = InputOf(p);
  const RunModels models(LoadWithWarnings(input.models_dir), p);
  const CellFrameParams frame = FrameOf(p);
  std::optional<core::Pose> X_RC = ReadRobotBase(p.cell_config);
  if (!X_RC) X_RC = ReadRobotBase(p.calibration);
  fs::create_directories(fs::path(p.out_dir) / "labels");
  if (p.figures) fs::create_directories(fs::path(p.out_dir) / "figures");
  // Inference, then (its own stage, on what inference wrote) the evaluation against the ground
  // truth where the scene has it. A failed image keeps what it had reached in its JSON (its
  // calibration, its belt) beside the error.
  auto process = [&](const datasets::BopImage& image) {
    json j = {{"ok", false}};
    std::optional<geometry::Belt> belt;
    try {
      belt = RunImage(image, models, p, frame, X_RC, j);
    } catch (const std::exception& e) {  // input errors, bugs, the system: report, go on
      SetImageError(j, e);
      return j;
    }
    try {
      evaluation::EvaluateRunImage(j, image.scene_dir, image.im_id, belt, models.truth,
                                   p.min_ssm_share);
    } catch (const std::exception& e) {  // the evaluation only: the grasps stand
      j["ground_truth_error"] = e.what();
    }
    return j;
  };
  BatchParams bp = batch_params;
  bp.outputs_complete = [&](const std::string& name) {
    return fs::exists(fs::path(p.out_dir) / "labels" / (name + ".png"));
  };
  const BatchSummary batch = ForEachImage(input.images, p.out_dir, process, bp);
  std::string csv;
  json summary_json;
  RunSummary summary = SummarizeRun(batch, csv, summary_json);
  datasets::WriteTextFile((fs::path(p.out_dir) / "poses_bop19.csv").string(), csv);
  summary.seconds = Ms(start) / 1e3;
  AddBatchKeys(summary_json, "run", bp, batch);
  summary_json["seconds"] = summary.seconds;
  datasets::WriteJsonFile((fs::path(p.out_dir) / "summary.json").string(), summary_json);
  return summary;
}

RunSummary SummarizeRun(const BatchSummary& batch, std::string& csv, json& summary_json) {
  // The summary, the table and the BOP file from the images' JSONs (a resumed run's too);
  // a failed image adds nothing half-way.
  RunSummary summary;
  csv = "scene_id,im_id,obj_id,score,R,t,time\n";
  json stage_totals = json::object();
  for (const json& image : batch.results) {
    if (!image.value("ok", false) || !image.contains("objects")) continue;
    csv += BopRowsFromJson(image);
    for (const auto& [stage, ms] : image.at("timings_ms").items())
      stage_totals[stage] = stage_totals.value(stage, 0.0) + ms.get<double>();
    std::vector<evaluation::GraspAtTruth> accepted;
    const json& objects = image.at("objects");
    for (size_t o = 0; o < objects.size(); ++o) {
      ObjectOutcome outcome =
          OutcomeFromJson(image.at("image").get<std::string>(), static_cast<int>(o), objects[o]);
      summary.objects++;
      summary.grasped += outcome.grasped ? 1 : 0;
      if (outcome.grasped && outcome.at_truth) accepted.push_back(*outcome.at_truth);
      summary.outcomes.push_back(std::move(outcome));
    }
    std::vector<int> top_layer;
    if (image.contains("top_layer_truth") && image.at("top_layer_truth").is_array())
      for (const json& t : image.at("top_layer_truth"))
        if (t.is_number_integer()) top_layer.push_back(t.get<int>());
    summary.at_truth.AddImage(image.value("ground_truth_objects", 0), accepted, top_layer);
    summary.at_truth.without_model += image.value("truth_objects_without_model", 0);
  }
  summary.resumed = batch.resumed;
  summary.scenes = batch.images;
  summary.scenes_failed = batch.failed;
  summary.internal_errors = batch.internal_errors;
  for (const json& f : batch.failures)
    summary.scene_errors.push_back(f.at("image").get<std::string>() + ": " +
                                   f.at("error").get<std::string>());
  json mean_stage = json::object();
  const int ok_scenes = summary.scenes - summary.scenes_failed;
  for (auto& [stage, ms] : stage_totals.items())
    mean_stage[stage] = ms.get<double>() / std::max(1, ok_scenes);
  const json at_truth = summary.at_truth.ToJson();
  summary_json = {{"scenes", summary.scenes},
                  {"scenes_failed", summary.scenes_failed},
                  {"resumed", summary.resumed},
                  {"internal_errors", summary.internal_errors},
                  {"scene_errors", summary.scene_errors},
                  {"objects", summary.objects},
                  {"grasped", summary.grasped},
                  {"ground_truth_objects", summary.at_truth.ground_truth_objects},
                  {"holds_at_truth", summary.at_truth.held},
                  {"accessible_at_truth", summary.at_truth.accessible},
                  {"robust", summary.at_truth.robust},
                  {"robust_share_of_ground_truth", at_truth.at("robust_share")},
                  {"at_truth", at_truth},
                  {"mean_stage_ms_per_scene", mean_stage}};
  AddWallClockCap(summary_json, batch);
  return summary;
}

std::string SummaryTable(const RunSummary& s) {
  std::ostringstream out;
  char line[400];
  std::snprintf(line, sizeof(line), "%-13s %3s %-22s %9s %8s %8s %9s %11s %8s  %s\n", "image",
                "obj", "model", "rot[deg]", "t[mm]", "SSM[mm]", "epsilon", "accessible", "time[ms]",
                "grasp");
  out << line;
  auto opt = [](const std::optional<double>& v, const char* fmt) {
    char b[32];
    if (!v) return std::string("-");
    std::snprintf(b, sizeof(b), fmt, *v);
    return std::string(b);
  };
  for (const ObjectOutcome& o : s.outcomes) {
    std::string grasp = o.grasped ? "ok" : "NO: " + o.reason;
    if (o.grasped && o.pick_pass > 0) grasp += " (pick pass " + std::to_string(o.pick_pass) + ")";
    if (o.grasped && o.at_truth)
      grasp += o.at_truth->robust ? ", robust"
               : o.at_truth->check.holds
                   ? ", holds (SSM kept " +
                         std::to_string(static_cast<int>(100 * o.at_truth->check.ssm_kept)) + " %)"
                   : ", NOT holding at truth: " + o.at_truth->check.reason;
    if (grasp.size() > 70) grasp = grasp.substr(0, 67) + "...";
    std::snprintf(line, sizeof(line), "%-13s %3d %-22s %9s %8s %8.2f %9.4f %5d/%-5d %8.1f  %s\n",
                  o.scene.c_str(), o.index, o.model.c_str(),
                  opt(o.rotation_error_deg, "%.2f").c_str(),
                  opt(o.translation_error_mm, "%.2f").c_str(), 1e3 * o.ssm, o.epsilon, o.accessible,
                  o.nodes, o.time_ms, grasp.c_str());
    out << line;
  }
  std::snprintf(line, sizeof(line),
                "%d scenes (%d failed), %d objects, %d grasped (verified, accessible, force "
                "closed)",
                s.scenes, s.scenes_failed, s.objects, s.grasped);
  out << line;
  std::snprintf(line, sizeof(line), "; %.1f s\n", s.seconds);
  out << line;
  out << s.at_truth.Line();
  for (const std::string& e : s.scene_errors) out << "  failed scene " << e << "\n";
  return out.str();
}

}  // namespace stablegrasp::pipeline
