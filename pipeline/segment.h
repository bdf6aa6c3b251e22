#pragma once
/// @file `stablegrasp segment`: the support plane and the segments of every image of a dataset,
/// as label images and JSON; and the segmentation scorer against labelled segments.

#include <functional>
#include <map>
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

/// The segments of a segmentation, the k-th labelled k: pixels, centroid (cell frame, m), height
/// (m, above the plane), area_m2, connected_group (its cluster, from 1), on_plane, rests_on (the
/// labels of the segments it rests on), layer (0: on nothing but the plane), top (nothing rests
/// on it) and image_cut (cut off a neighbour along an edge of the grey image).
nlohmann::json SegmentsToJson(const perception::Segmentation& segmentation);
/// The JSON of an image's segmentation: plane (cell frame), plane_inliers, plane_rms_mm,
/// segmenter, and "clusters": one per label (k-th = label k): for "convex" the segments
/// (SegmentsToJson), for "connected" the clusters (pixels, centroid, height, area_m2, surfaces).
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

}  // namespace stablegrasp::pipeline
