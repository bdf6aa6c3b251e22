#include "evaluation/segmentation.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <vector>

#include "core/error.h"
#include "datasets/bop.h"
#include "datasets/json_io.h"
#include "datasets/label_png.h"

namespace stablegrasp::evaluation {

namespace fs = std::filesystem;
using nlohmann::json;
using datasets::ReadLabelPng;

namespace {
std::string Id6(int id) {
  char b[16];
  std::snprintf(b, sizeof b, "%06d", id);
  return b;
}
}  // namespace

SegmentationScore& SegmentationScore::operator+=(const SegmentationScore& o) {
  segments += o.segments, matched += o.matched, iou_sum += o.iou_sum;
  over_segmented += o.over_segmented, under_segmented += o.under_segmented;
  predicted += o.predicted;
  truth_pixels += o.truth_pixels, weighted_iou_sum += o.weighted_iou_sum;
  missed_pixels += o.missed_pixels, extra_pixels += o.extra_pixels;
  return *this;
}

SegmentationScore ScoreSegmentation(const core::Image<int32_t>& truth,
                                    const core::Image<int32_t>& predicted) {
  core::ThrowInputErrorUnless(truth.width == predicted.width && truth.height == predicted.height,
                              "the label image is " + std::to_string(predicted.width) + "x" +
                                  std::to_string(predicted.height) + " but the truth is " +
                                  std::to_string(truth.width) + "x" + std::to_string(truth.height));
  std::map<int, int> g_size, p_size;
  std::map<std::pair<int, int>, int> both;
  for (size_t i = 0; i < truth.data.size(); ++i) {
    const int g = truth.data[i], q = predicted.data[i];
    if (g > 0) ++g_size[g];
    if (q > 0) ++p_size[q];
    if (g > 0 && q > 0) ++both[{g, q}];
  }
  SegmentationScore s;
  s.segments = static_cast<int>(g_size.size());
  s.predicted = static_cast<int>(p_size.size());
  std::map<int, double> best_iou;
  std::map<int, std::pair<int, int>> most;  // truth -> (overlap, predicted size) of its p
  std::map<int, int> parts_of_truth, truths_covered;
  for (const auto& [gq, n] : both) {
    const auto [g, q] = gq;
    const double iou = static_cast<double>(n) / (g_size[g] + p_size[q] - n);
    best_iou[g] = std::max(best_iou[g], iou);
    if (n > most[g].first) most[g] = {n, p_size[q]};
    if (2 * n > p_size[q] && 10 * n >= g_size[g]) ++parts_of_truth[g];
    if (2 * n >= g_size[g]) ++truths_covered[q];
  }
  for (const auto& [g, size] : g_size) {
    const double iou = best_iou.count(g) ? best_iou[g] : 0.0;
    const auto [overlap, p] = most.count(g) ? most[g] : std::pair<int, int>{0, 0};
    s.iou_sum += iou;
    s.matched += iou >= 0.5 ? 1 : 0;
    s.truth_pixels += size;
    s.weighted_iou_sum += size * iou;
    s.missed_pixels += size - overlap;
    s.extra_pixels += p - overlap;
  }
  for (const auto& [g, parts] : parts_of_truth) s.over_segmented += parts >= 2 ? 1 : 0;
  for (const auto& [q, covered] : truths_covered) s.under_segmented += covered >= 2 ? 1 : 0;
  return s;
}

core::Image<int32_t> ReadTruthSegments(const std::string& scene_dir, int im_id) {
  const fs::path root(scene_dir);
  const fs::path labels = root / "labels" / (Id6(im_id) + ".png");
  if (fs::exists(labels)) {
    core::Image<int32_t> l = ReadLabelPng(labels.string());
    for (int32_t& v : l.data) v = v >= 10 ? v : 0;  // 1-9: the table
    return l;
  }
  core::Image<int32_t> out;
  std::error_code ec;
  std::vector<fs::path> masks;
  for (const auto& e : fs::directory_iterator(root / "mask_visib", ec)) {
    const std::string n = e.path().filename().string();
    if (n.rfind(Id6(im_id) + "_", 0) == 0 && e.path().extension() == ".png")
      masks.push_back(e.path());
  }
  std::sort(masks.begin(), masks.end());
  for (size_t k = 0; k < masks.size(); ++k) {
    const core::Image<int32_t> m = ReadLabelPng(masks[k].string());
    if (out.empty()) out = core::Image<int32_t>(m.width, m.height, 0);
    core::ThrowInputErrorUnless(m.width == out.width && m.height == out.height,
                                "mask '" + masks[k].string() + "' has another size");
    for (size_t i = 0; i < m.data.size(); ++i)
      if (m.data[i] > 0) out.data[i] = static_cast<int32_t>(k + 1);
  }
  return out;
}

SceneKinds::SceneKinds(const std::string& dataset_dir, const std::string& file) {
  if (file.empty()) {
    const fs::path info = fs::path(dataset_dir) / "dataset_info.json";
    if (!fs::exists(info)) return;
    const json j = datasets::ReadJsonFile(info.string());
    if (j.contains("pile")) otherwise_ = "pile";
    else if (j.contains("clutter") && j.at("clutter").is_number())
      otherwise_ = j.at("clutter").get<double>() > 0 ? "touching" : "separated";
    return;
  }
  const json j = datasets::ReadJsonFile(file);
  core::ThrowInputErrorUnless(j.is_object(), "'" + file + "': scene kinds must be a JSON object");
  otherwise_ = "other";
  for (const auto& [kind, ids] : j.items()) {
    core::ThrowInputErrorUnless(ids.is_array(), "'" + file + "': '" + kind + "' must list ids");
    for (const json& id : ids) {
      int first = 0, last = 0;
      if (id.is_number_integer()) {
        first = last = id.get<int>();
      } else {
        const std::string r = id.is_string() ? id.get<std::string>() : "";
        core::ThrowInputErrorUnless(std::sscanf(r.c_str(), "%d-%d", &first, &last) == 2 &&
                                        first <= last && last - first < 1000000,
                                    "'" + file + "': '" + id.dump() +
                                        "' is neither a scene id nor a range 'first-last'");
      }
      for (int k = first; k <= last; ++k) {
        const auto [it, fresh] = by_id_.emplace(k, kind);
        core::ThrowInputErrorUnless(fresh || it->second == kind,
                                    "'" + file + "': scene " + std::to_string(k) + " is both " +
                                        it->second + " and " + kind);
      }
    }
  }
}

std::string SceneKinds::Of(int scene_id) const {
  const auto it = by_id_.find(scene_id);
  return it == by_id_.end() ? otherwise_ : it->second;
}

namespace {

json ScoreJson(const SegmentationScore& t) {
  return {{"segments", t.segments},
          {"matched_iou_0.5", t.matched},
          {"segment_recall", t.recall()},
          {"mean_iou", t.mean_iou()},
          {"weighted_overlap", t.weighted_overlap()},
          {"over_segmentation_rate", t.over_segmentation_rate()},
          {"under_segmentation_rate", t.under_segmentation_rate()},
          {"over_segmented", t.over_segmented},
          {"under_segmented", t.under_segmented},
          {"predicted", t.predicted}};
}

std::string ScoreLine(const std::string& head, const SegmentationScore& t) {
  char buf[400];
  std::snprintf(buf, sizeof(buf),
                "%s | truth segments %d | matched at IoU >= 0.5: %d (%.1f %%) | mean IoU %.3f | "
                "weighted overlap %.3f | over-/under-segmentation rate %.3f / %.3f | "
                "over-segmented %d | under-segmented %d\n",
                head.c_str(), t.segments, t.matched, 100 * t.recall(), t.mean_iou(),
                t.weighted_overlap(), t.over_segmentation_rate(), t.under_segmentation_rate(),
                t.over_segmented, t.under_segmented);
  return buf;
}

}  // namespace

SegmentationEvaluation EvaluateSegmentation(const std::string& dataset_dir,
                                            const std::string& results_dir,
                                            const std::string& split,
                                            const std::string& scene_kinds) {
  SegmentationEvaluation ev;
  const SceneKinds kinds(dataset_dir, scene_kinds);
  const datasets::BopImageList list = datasets::ListBopImages(dataset_dir, split);
  for (const datasets::BopImage& image : list.images) {
    const core::Image<int32_t> truth = ReadTruthSegments(image.scene_dir, image.im_id);
    if (truth.empty()) continue;
    const fs::path labels = fs::path(results_dir) / "labels" / (image.name() + ".png");
    if (!fs::exists(labels)) {
      ev.missing++;
      ev.per_image.push_back({{"image", image.name()}, {"error", "no label image"}});
      continue;
    }
    const SegmentationScore s = ScoreSegmentation(truth, ReadLabelPng(labels.string()));
    const std::string kind = kinds.Of(image.scene_id);
    ev.images++;
    ev.pooled += s;
    ev.by_kind[kind] += s;
    json row = ScoreJson(s);
    row["image"] = image.name(), row["kind"] = kind, row["matched"] = s.matched;
    ev.per_image.push_back(row);
  }
  char head[100];
  std::snprintf(head, sizeof(head), "segmentation: %d images (%d without labels)", ev.images,
                ev.missing);
  ev.table = ScoreLine(head, ev.pooled);
  json by_kind = json::object();
  for (const auto& [kind, score] : ev.by_kind) {
    if (ev.by_kind.size() > 1) ev.table += ScoreLine("  " + kind, score);
    by_kind[kind] = ScoreJson(score);
  }
  json out = ScoreJson(ev.pooled);
  out["images"] = ev.images;
  out["images_without_labels"] = ev.missing;
  out["by_scene_kind"] = by_kind;
  out["per_image"] = ev.per_image;
  datasets::WriteJsonFile((fs::path(results_dir) / "segmentation_evaluation.json").string(), out);
  return ev;
}

}  // namespace stablegrasp::evaluation
