#include "pipeline/localize.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <numbers>
#include <set>
#include <sstream>
#include <tuple>

#include "core/error.h"
#include "core/process.h"
#include "core/stats.h"
#include "datasets/bop.h"
#include "datasets/json_io.h"
#include "datasets/label_png.h"
#include "pipeline/calibration_io.h"
#include "pipeline/segment.h"

namespace stablegrasp::pipeline {
namespace {

namespace fs = std::filesystem;
using core::Clock;
using nlohmann::json;
constexpr auto Ms = core::MillisecondsSince;

std::string BopRow(int scene, int im, int obj, double score, const core::Pose& X_KO,
                   double seconds) {
  std::ostringstream s;
  s.precision(9);
  s << scene << "," << im << "," << obj << "," << score << ",";
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) s << (r || c ? " " : "") << X_KO.linear()(r, c);
  s << "," << 1e3 * X_KO.translation().x() << " " << 1e3 * X_KO.translation().y() << " "
    << 1e3 * X_KO.translation().z() << "," << seconds;
  return s.str();
}

// The smallest top-view (x, y) distance between two clouds (cell frame), over at most about
// kMaxGapPoints of each; infinite when their boxes are farther apart than `within`.
}  // namespace

std::string BopRowsFromJson(const json& image) {
  std::string out;
  if (!image.value("ok", false) || !image.contains("objects")) return out;
  const double seconds = image.at("timings_ms").at("total").get<double>() / 1e3;
  for (const json& o : image.at("objects"))
    if (o.value("found", false))
      out += BopRow(datasets::IntOf(image.at("scene_id")), datasets::IntOf(image.at("im_id")),
                    datasets::IntOf(o.at("obj_id")), o.at("score").get<double>(),
                    datasets::PoseFromJson(o.at("X_KO")), seconds) +
             "\n";
  return out;
}

LocalizeSummary SummarizeLocalize(const BatchSummary& batch, std::string& csv, json& summary_json) {
  // The summary and the BOP file from the images' JSONs (those of a resumed run too).
  LocalizeSummary summary;
  csv = "scene_id,im_id,obj_id,score,R,t,time\n";  // rows in image order
  for (const json& image : batch.results) {
    csv += BopRowsFromJson(image);
    if (!image.value("ok", false) || !image.contains("objects")) continue;
    for (const json& o : image.at("objects")) {
      summary.objects++;
      summary.objects_found += o.value("found", false) ? 1 : 0;
    }
  }
  summary.resumed = batch.resumed;
  summary.scenes = batch.images;
  summary.scenes_failed = batch.failed;
  summary.internal_errors = batch.internal_errors;
  summary.failures = batch.failures;
  summary_json = {{"scenes", summary.scenes},  // images, as in run's summary
                  {"scenes_failed", summary.scenes_failed},
                  {"internal_errors", summary.internal_errors},
                  {"failures", summary.failures},
                  {"clusters", summary.objects},
                  {"found", summary.objects_found},
                  {"resumed", batch.resumed}};
  AddWallClockCap(summary_json, batch);
  return summary;
}

LocalizeSummary LocalizeDataset(const LocalizeParams& p, const BatchParams& batch_params) {
  const auto start = Clock::now();
  core::ThrowInputErrorUnless(!p.out_dir.empty(), "--out is required");
  const datasets::BopImageList images = datasets::ListBopImages(p.dataset_dir, p.split, p.targets);
  const registration::LoadedModels models = registration::LoadModels(
      !p.models_dir.empty()
          ? p.models_dir
          : (fs::path(p.dataset_dir) / (p.models_eval ? "models_eval" : "models")).string());
  for (const std::string& w : models.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  for (const std::string& w : registration::ModelScaleWarnings(models))
    std::fprintf(stderr, "warning: %s\n", w.c_str());
  const registration::ModelLibrary library(models.prepared, 0.0015, models.ids, p.cache_dir);
  CellFrameParams frame = p.frame;
  if (!p.calibration.empty()) {
    frame.calibration = ReadCalibration(p.calibration);
    frame.calibration_path = p.calibration;
  }
  perception::SensorProfile::Named(p.sensor);  // an unknown name fails before any image

  const fs::path labels_dir = fs::path(p.out_dir) / "labels";
  fs::create_directories(labels_dir);
  LocalizeSummary summary;
  BatchParams bp = batch_params;
  bp.outputs_complete = [&](const std::string& name) {
    return fs::exists(labels_dir / (name + ".png"));
  };
  const BatchSummary batch = ForEachImage(
      images, p.out_dir,
      [&](const datasets::BopImage& image) {
        const auto image_start = Clock::now();
        const datasets::SceneView view = datasets::ReadBopScene(image.scene_dir, image.im_id);
        const double read_ms = Ms(image_start);
        const FramedLocalization framed = LocalizeInCellFrame(view, frame, library, p);
        const double load_ms = read_ms + framed.frame_ms;  // reading it and its cell frame
        const CellFrame& cell = framed.cell;
        const SceneLocalization& loc = framed.localization;
        const perception::Segmentation& seg = loc.segmentation;
        json j = {{"cell_frame", cell.report}, {"X_CK", datasets::PoseToJson(cell.X_CK)}};
        j["belt"] = {{"found", seg.belt_found},
                     {"plane", {seg.plane[0], seg.plane[1], seg.plane[2], seg.plane[3]}},
                     {"inliers", seg.plane_inliers},
                     {"rms_mm", 1e3 * seg.plane_rms}};
        j["sensor"] = {{"profile", loc.sensor.name},
                       {"sigma_at_1m_mm", 1e3 * loc.sensor.Sigma(1.0, view.camera.fx)}};
        if (!seg.belt_found) {
          j["ok"] = false;
          j["error"] = seg.reason;
          return j;
        }
        if (!seg.reason.empty()) j["segmentation"] = seg.reason;
        j["small_clusters_dropped"] = seg.small_clusters_dropped;
        j["segments"] = SegmentsToJson(seg);
        datasets::WriteLabelPng((labels_dir / (image.name() + ".png")).string(),
                      perception::ClusterLabels(seg));
        json objects = json::array();
        int cut = 0, skipped = 0;
        for (const LocalizedObject& o : loc.objects) {
          objects.push_back(LocalizedObjectToJson(o, library, cell.X_CK));
          cut += o.registration.budget_cut ? 1 : 0;
          skipped += o.registration.skipped ? 1 : 0;
        }
        const double seconds = Ms(image_start) / 1e3;
        j["objects"] = objects;
        j["budget_cut"] = cut;
        j["skipped_small"] = skipped;
        if (loc.wall_cap_hit) j["wall_clock_cap"] = true;
        j["timings_ms"] = {{"load", load_ms},
                           {"segment", loc.segment_ms},
                           {"register", loc.register_ms},
                           {"register_work", loc.work_ms},
                           {"total", 1e3 * seconds}};
        return j;
      },
      bp);
  std::string csv;
  json summary_json;
  summary = SummarizeLocalize(batch, csv, summary_json);
  datasets::WriteTextFile((fs::path(p.out_dir) / "poses_bop19.csv").string(), csv);
  summary.seconds = Ms(start) / 1e3;
  AddBatchKeys(summary_json, "localize", bp, batch);
  summary_json["cell_frame"] = p.frame.source;
  summary_json["sensor"] = p.sensor;
  summary_json["seconds"] = summary.seconds;
  datasets::WriteJsonFile((fs::path(p.out_dir) / "summary.json").string(), summary_json);
  return summary;
}

}  // namespace stablegrasp::pipeline
