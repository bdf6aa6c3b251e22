#include "pipeline/segment.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>

#include "core/error.h"
#include "core/process.h"
#include "datasets/bop.h"
#include "datasets/json_io.h"
#include "datasets/label_png.h"

namespace stablegrasp::pipeline {

namespace fs = std::filesystem;
using nlohmann::json;

core::Image<int32_t> SegmentationLabels(const perception::Segmentation& s,
                                        const std::string& mode) {
  return mode == "connected" ? perception::ClusterLabels(s) : s.segment_labels;
}

json SegmentsToJson(const perception::Segmentation& s) {
  json out = json::array();
  for (size_t k = 0; k < s.segments.size(); ++k) {
    const perception::Segment& seg = s.segments[k];
    json rests_on = json::array();
    for (int b : seg.support.rests_on) rests_on.push_back(b + 1);
    out.push_back({{"label", k + 1},
                   {"pixels", seg.pixels},
                   {"centroid", datasets::VectorToJson(seg.centroid_C)},
                   {"height", seg.height},
                   {"area_m2", seg.area},
                   {"connected_group", seg.cluster + 1},
                   {"on_plane", seg.support.on_plane},
                   {"rests_on", rests_on},
                   {"layer", seg.support.layer},
                   {"top", seg.support.top},
                   {"image_cut", seg.image_cut}});
  }
  return out;
}

json SegmentationToJson(const perception::Segmentation& s, const std::string& mode) {
  json j = {{"plane_found", s.belt_found},
            {"plane", {s.plane[0], s.plane[1], s.plane[2], s.plane[3]}},
            {"plane_inliers", s.plane_inliers},
            {"plane_rms_mm", 1e3 * s.plane_rms},
            {"labels", mode},
            {"segmenter", s.method},
            {"small_clusters_dropped", s.small_clusters_dropped}};
  if (!s.reason.empty()) j["reason"] = s.reason;
  json clusters = json::array();
  if (mode == "connected") {
    for (size_t c = 0; c < s.clusters.size(); ++c) {
      double area = 0, height = 0;
      int segments = 0;
      for (const auto& seg : s.segments)
        if (seg.cluster == static_cast<int>(c))
          area += seg.area, height = std::max(height, seg.height), ++segments;
      const Eigen::Vector3d centroid = s.clusters[c].points.rowwise().mean();
      clusters.push_back({{"label", c + 1},
                          {"pixels", s.clusters[c].size()},
                          {"centroid", datasets::VectorToJson(centroid)},
                          {"height", height},
                          {"area_m2", area},
                          {"surfaces", segments}});
    }
  } else {
    clusters = SegmentsToJson(s);
  }
  j["clusters"] = clusters;
  return j;
}

BatchSummary SegmentDataset(const SegmentParams& p, const BatchParams& batch_params) {
  core::ThrowInputErrorUnless(!p.out_dir.empty(), "--out is required");
  core::ThrowInputErrorUnless(p.mode == "convex" || p.mode == "connected",
                              "--mode must be convex or connected, not '" + p.mode + "'");
  const datasets::BopImageList list = datasets::ListBopImages(p.dataset_dir, p.split, p.targets);
  const fs::path labels_dir = fs::path(p.out_dir) / "labels";
  fs::create_directories(labels_dir);
  BatchParams bp = batch_params;
  bp.outputs_complete = [&](const std::string& name) {
    return fs::exists(labels_dir / (name + ".png"));
  };
  BatchSummary summary = ForEachImage(
      list, p.out_dir,
      [&](const datasets::BopImage& image) {
        const auto start = core::Clock::now();
        const datasets::SceneView view = datasets::ReadBopScene(image.scene_dir, image.im_id);
        const CellFrame frame = ChooseCellFrame(view, p.frame);
        perception::SegmentationParams sp = p.segmentation;
        if (view.cell) sp.LimitToBelt(view.cell->belt.width, view.cell->belt.length);
        const auto seg_start = core::Clock::now();
        const perception::Segmentation seg =
            perception::SegmentScene(view.depth, view.camera, frame.X_CK, sp, &view.gray);
        const double seg_ms = core::MillisecondsSince(seg_start);
        // Without a support plane (a bin, a wall) the segments stand, and the JSON says so.
        core::ThrowInputErrorUnless(seg.belt_found || !seg.segments.empty(), seg.reason);
        datasets::WriteLabelPng((labels_dir / (image.name() + ".png")).string(),
                      SegmentationLabels(seg, p.mode));
        json j = SegmentationToJson(seg, p.mode);
        j["cell_frame"] = frame.report;
        j["X_CK"] = datasets::PoseToJson(frame.X_CK);
        j["timings_ms"] = {{"segment", seg_ms}, {"total", core::MillisecondsSince(start)}};
        return j;
      },
      bp);
  json summary_json = SegmentSummaryJson(summary);
  AddBatchKeys(summary_json, "segment", bp, summary);
  summary_json["seconds"] = summary.seconds;
  summary_json["labels"] = p.mode;
  datasets::WriteJsonFile((fs::path(p.out_dir) / "summary.json").string(), summary_json);
  return summary;
}

json SegmentSummaryJson(const BatchSummary& batch) {
  return {{"images", batch.images},
          {"failed", batch.failed},
          {"resumed", batch.resumed},
          {"internal_errors", batch.internal_errors},
          {"failures", batch.failures}};
}

}  // namespace stablegrasp::pipeline
