#pragma once
/// @file `stablegrasp evaluate`, its segmentation part: label images against labelled truth
/// segments, pooled and per kind of scene.

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <string>

#include "core/image.h"

namespace stablegrasp::evaluation {

/// Segments against labelled truth, both label images (0 = no segment). A truth segment is
/// matched when some predicted segment overlaps it with IoU >= 0.5; it is over-segmented when
/// two or more predicted segments lie mostly (> 50 % of their pixels) in it, each covering >= 10 %
/// of it; a predicted segment under-segments when it covers >= 50 % of two or more truth segments.
/// Pixel rates as the field scores them (Richtsfeld et al. 2012, Stein et al. 2014), each truth
/// segment g with the predicted segment p that overlaps it most: the over-segmentation rate is the
/// share of truth pixels outside their p (sum |g \ p| / sum |g|), the under-segmentation rate the
/// pixels of each p outside its g over the truth pixels (sum |p \ g| / sum |g|), and the weighted
/// overlap each g's best IoU weighted by its size (sum |g| IoU / sum |g|).
struct SegmentationScore {
  int segments{0};  ///< Truth segments.
  int matched{0};
  double iou_sum{0};  ///< Of each truth segment's best IoU.
  int over_segmented{0};
  int under_segmented{0};
  int predicted{0};
  double truth_pixels{0};
  double weighted_iou_sum{0};  ///< sum |g| x g's best IoU.
  double missed_pixels{0};  ///< sum |g \ p|.
  double extra_pixels{0};   ///< sum |p \ g|.
  double recall() const { return segments > 0 ? static_cast<double>(matched) / segments : 0; }
  double mean_iou() const { return segments > 0 ? iou_sum / segments : 0; }
  double weighted_overlap() const { return truth_pixels > 0 ? weighted_iou_sum / truth_pixels : 0; }
  double over_segmentation_rate() const {
    return truth_pixels > 0 ? missed_pixels / truth_pixels : 0;
  }
  double under_segmentation_rate() const {
    return truth_pixels > 0 ? extra_pixels / truth_pixels : 0;
  }
  SegmentationScore& operator+=(const SegmentationScore& o);
};
SegmentationScore ScoreSegmentation(const core::Image<int32_t>& truth,
                                    const core::Image<int32_t>& predicted);

/// The truth segments of an image: labels/{im:06d}.png in the scene folder (mOSD's convention:
/// 0 no data, 1-9 the table, >= 10 a segment), else the BOP masks mask_visib/{im:06d}_*.png (one
/// segment each). Empty when the scene has neither. @throws core::InputError for a corrupt file.
core::Image<int32_t> ReadTruthSegments(const std::string& scene_dir, int im_id);

/// The kind of scene each scene id of a dataset is, for scores per kind: from `file` when given
/// (JSON {"kind": [ids or "first-last" ranges, ...]}), else from the dataset's dataset_info.json
/// (a generated set: "separated" for clutter 0, "touching" above, "pile" for piles), else "all".
/// @throws core::InputError for a malformed file or an id given two kinds.
class SceneKinds {
 public:
  SceneKinds(const std::string& dataset_dir, const std::string& file = "");
  std::string Of(int scene_id) const;

 private:
  std::map<int, std::string> by_id_;
  std::string otherwise_{"all"};
};

struct SegmentationEvaluation {
  int images{0};   ///< With truth segments and results.
  int missing{0};  ///< With truth but no label image in the results.
  SegmentationScore pooled;
  std::map<std::string, SegmentationScore> by_kind;  ///< SceneKinds' kinds.
  nlohmann::json per_image = nlohmann::json::array();
  std::string table;
};
/// Scores results_dir/labels/ against the dataset's truth segments, pooled and per kind of scene
/// (SceneKinds of `scene_kinds`); writes results_dir/segmentation_evaluation.json.
SegmentationEvaluation EvaluateSegmentation(const std::string& dataset_dir,
                                            const std::string& results_dir,
                                            const std::string& split = "test",
                                            const std::string& scene_kinds = "");

}  // namespace stablegrasp::evaluation
