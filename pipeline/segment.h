#pragma once
/// @file `stablegrasp segment`: the support plane and the segments of every image of a dataset,
/// as label images and JSON; and the segmentation scorer against labelled segments.

#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "core/image.h"
#include "perception/segmentation.h"
#include "pipeline/batch.h"
#include "pipeline/cell_frame.h"

namespace stablegrasp::pipeline {

struct SegmentParams {
  std::string dataset_dir;
  std::string out_dir;
  std::string split{"test"};
  std::string targets;  ///< BOP test_targets_bop19.json: only those images.
  CellFrameParams frame;
  /// What a label is: "convex" (each surface cut at depth edges and concave creases: a stacked or
  /// touching box apart) or "connected" (touching surfaces together, as localize registers them).
  std::string mode{"convex"};
  perception::SegmentationParams segmentation;
};

/// The JSON of an image's segmentation: plane (cell frame), plane_inliers, plane_rms_mm, and
/// "clusters": one per label (k-th = label k) with pixels, centroid (cell frame, m), height (m),
/// area_m2, and for "convex" the connected group it belongs to.
nlohmann::json SegmentationToJson(const perception::Segmentation& segmentation,
                                  const std::string& mode);
/// The label image of `mode`.
core::Image<int32_t> SegmentationLabels(const perception::Segmentation& segmentation,
                                        const std::string& mode);

/// Segments every image: out_dir/scenes/{scene:06d}_{im:06d}.json, out_dir/labels/ (same names,
/// uint16 PNG), out_dir/summary.json; `batch` as for LocalizeDataset.
BatchSummary SegmentDataset(const SegmentParams& params, const BatchParams& batch = {});
/// segment's summary.json counts from a batch (the caller adds command, shard, fingerprint,
/// shard_images, seconds, labels). Shared by segment and merge.
nlohmann::json SegmentSummaryJson(const BatchSummary& batch);

/// Segments against labelled truth, both label images (0 = no segment). A truth segment is
/// matched when some predicted segment overlaps it with IoU >= 0.5; it is over-segmented when
/// two or more predicted segments lie mostly (> 50 % of their pixels) in it, each covering >= 10 %
/// of it; a predicted segment under-segments when it covers >= 50 % of two or more truth segments.
struct SegmentationScore {
  int segments{0};  ///< Truth segments.
  int matched{0};
  double iou_sum{0};  ///< Of each truth segment's best IoU.
  int over_segmented{0};
  int under_segmented{0};
  int predicted{0};
  double recall() const { return segments > 0 ? static_cast<double>(matched) / segments : 0; }
  double mean_iou() const { return segments > 0 ? iou_sum / segments : 0; }
  SegmentationScore& operator+=(const SegmentationScore& o);
};
SegmentationScore ScoreSegmentation(const core::Image<int32_t>& truth,
                                    const core::Image<int32_t>& predicted);

/// The truth segments of an image: labels/{im:06d}.png in the scene folder (mOSD's convention:
/// 0 no data, 1-9 the table, >= 10 a segment), else the BOP masks mask_visib/{im:06d}_*.png (one
/// segment each). Empty when the scene has neither. @throws core::InputError for a corrupt file.
core::Image<int32_t> ReadTruthSegments(const std::string& scene_dir, int im_id);

struct SegmentationEvaluation {
  int images{0};   ///< With truth segments and results.
  int missing{0};  ///< With truth but no label image in the results.
  SegmentationScore pooled;
  nlohmann::json per_image = nlohmann::json::array();
  std::string table;
};
/// Scores results_dir/labels/ against the dataset's truth segments; writes
/// results_dir/segmentation_evaluation.json.
SegmentationEvaluation EvaluateSegmentation(const std::string& dataset_dir,
                                            const std::string& results_dir,
                                            const std::string& split = "test");

}  // namespace stablegrasp::pipeline
