#include "evaluation/poses.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <tuple>
#include <vector>

#include "core/error.h"
#include "core/stats.h"
#include "datasets/bop.h"
#include "datasets/json_io.h"
#include "evaluation/pose_errors.h"

namespace stablegrasp::evaluation {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Models = std::map<int, geometry::ProductModel>;

/// Each model's error points and their diameter, computed once (a scene may list many images).
struct ErrorGeometry {
  core::Points3 points;
  double diameter{0};
};
class ErrorGeometries {
 public:
  const ErrorGeometry& Of(int obj_id, const core::TriangleMesh& mesh) {
    auto [it, added] = by_id_.try_emplace(obj_id);
    if (added) {
      it->second.points = PoseErrorPoints(mesh);
      const core::Points3& pts = it->second.points;
      for (Eigen::Index i = 0; i < pts.cols(); ++i)
        it->second.diameter =
            std::max(it->second.diameter, (pts.colwise() - pts.col(i)).colwise().norm().maxCoeff());
    }
    return it->second;
  }

 private:
  std::map<int, ErrorGeometry> by_id_;
};

/// The errors of every identified object, pooled over images.
struct PooledErrors {
  std::vector<double> rot, trans, add, adds, mssd;
};

/// The found objects of an image's result JSON: (obj_id, X_KO); none without the file.
std::vector<std::pair<int, core::Pose>> ReadEstimates(const fs::path& result) {
  std::vector<std::pair<int, core::Pose>> estimates;
  if (!fs::exists(result)) return estimates;
  const json r = datasets::ReadJsonFile(result.string());
  try {
    if (r.contains("objects"))
      for (const auto& o : r.at("objects"))
        if (o.value("found", false))
          estimates.emplace_back(datasets::IntOf(o.at("obj_id")),
                                 datasets::PoseFromJson(o.at("X_KO")));
  } catch (const json::exception& e) {
    throw core::InputError("malformed result '" + result.string() + "': " + e.what());
  }
  return estimates;
}

/// One image: every true object with a model paired with an estimate, its errors recorded.
void EvaluateImage(const std::string& image, const std::vector<datasets::GroundTruth>& truth,
                   const std::vector<std::pair<int, core::Pose>>& estimates, const Models& models,
                   ErrorGeometries& geometries, PoseEvaluation& ev, PooledErrors& pooled,
                   json& per_object) {
  // One estimate per true object and one true object per estimate: the pairs within half the
  // true object's diameter, nearest first (two true objects never share an estimate).
  std::vector<const ErrorGeometry*> geometry(truth.size(), nullptr);
  std::vector<std::tuple<double, size_t, size_t>> pairs;
  for (size_t g = 0; g < truth.size(); ++g) {
    const auto it = models.find(truth[g].obj_id);
    if (it == models.end()) continue;
    geometry[g] = &geometries.Of(truth[g].obj_id, it->second.mesh);
    for (size_t e = 0; e < estimates.size(); ++e) {
      const double d = (estimates[e].second.translation() - truth[g].X_KO.translation()).norm();
      if (d < 0.5 * geometry[g]->diameter) pairs.emplace_back(d, g, e);
    }
  }
  const std::vector<int> match = PairNearestFirst(std::move(pairs), truth.size(), estimates.size());
  for (size_t g = 0; g < truth.size(); ++g) {
    const datasets::GroundTruth& gt = truth[g];
    ev.objects++;
    const bool visible = gt.visib_fract < 0 || gt.visib_fract >= kVisibleShare;
    ev.visible_objects += visible ? 1 : 0;
    const auto it = models.find(gt.obj_id);
    if (it == models.end()) continue;
    const int best = match[g];
    json record = {{"image", image},
                   {"obj_id", gt.obj_id},
                   {"estimated_obj_id",
                    best < 0 ? json(nullptr) : json(estimates[static_cast<size_t>(best)].first)},
                   {"visib_fract", gt.visib_fract}};
    if (best < 0 || estimates[static_cast<size_t>(best)].first != gt.obj_id) {
      record["identified"] = false;
      per_object.push_back(record);
      continue;
    }
    ev.identified++;
    const PoseErrors e = ComparePoses(geometry[g]->points, it->second.symmetry,
                                      estimates[static_cast<size_t>(best)].second, gt.X_KO);
    pooled.add.push_back(e.add_mm), pooled.adds.push_back(e.adds_mm);
    pooled.mssd.push_back(e.mssd_mm), pooled.rot.push_back(e.rotation_deg);
    pooled.trans.push_back(e.translation_mm);
    const bool recalled = 1e-3 * e.mssd_mm < 0.1 * geometry[g]->diameter;
    ev.recalled += recalled ? 1 : 0;
    ev.visible_recalled += recalled && visible ? 1 : 0;
    record["identified"] = true;
    record["rotation_deg"] = e.rotation_deg;
    record["translation_mm"] = e.translation_mm;
    record["add_mm"] = e.add_mm;
    record["adds_mm"] = e.adds_mm;
    record["mssd_mm"] = e.mssd_mm;
    record["recalled"] = recalled;
    per_object.push_back(record);
  }
}

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? std::nan("") : s / v.size();
}

/// The medians and means, and the table's first three lines.
void Summarize(const PooledErrors& pooled, PoseEvaluation& ev) {
  ev.median_rotation_deg = core::Median(pooled.rot);
  ev.median_translation_mm = core::Median(pooled.trans);
  ev.mean_add_mm = Mean(pooled.add), ev.mean_adds_mm = Mean(pooled.adds);
  ev.mean_mssd_mm = Mean(pooled.mssd);
  char buf[600];
  std::snprintf(buf, sizeof(buf),
                "objects %d | identified %d (%.1f %%) | recall MSSD < 0.1 d: %d (%.1f %%)\n"
                "median error: rotation %.3f deg (symmetry-aware), translation %.3f mm\n"
                "mean ADD %.2f mm, ADD-S %.2f mm, MSSD %.2f mm (identified objects)\n"
                "objects at least %.0f %% visible %d | recall: %d (%.1f %%)\n",
                ev.objects, ev.identified, 100.0 * ev.identified / std::max(ev.objects, 1),
                ev.recalled, 100.0 * ev.recalled / std::max(ev.objects, 1), ev.median_rotation_deg,
                ev.median_translation_mm, ev.mean_add_mm, ev.mean_adds_mm, ev.mean_mssd_mm,
                100 * kVisibleShare, ev.visible_objects, ev.visible_recalled,
                100.0 * ev.visible_recalled / std::max(ev.visible_objects, 1));
  ev.table = buf;
}

/// Per model, where the misses are: a line of the table and evaluation.json's "per_model".
json PerModel(const json& per_object, const Models& models, std::string& table) {
  struct Counts {
    std::string name;
    int objects{0}, identified{0}, recalled{0};
  };
  std::map<int, Counts> per_model;
  for (const json& r : per_object) {
    Counts& c = per_model[datasets::IntOf(r.at("obj_id"))];
    const auto it = models.find(datasets::IntOf(r.at("obj_id")));
    if (it != models.end()) c.name = it->second.name;
    c.objects++;
    c.identified += r.value("identified", false) ? 1 : 0;
    c.recalled += r.value("recalled", false) ? 1 : 0;
  }
  table += "per model (objects / identified / recalled):";
  json out = json::object();
  for (const auto& [id, c] : per_model) {
    table += " " + (c.name.empty() ? std::to_string(id) : c.name) + " " +
             std::to_string(c.objects) + "/" + std::to_string(c.identified) + "/" +
             std::to_string(c.recalled) + ";";
    out[std::to_string(id)] = {{"name", c.name},
                               {"objects", c.objects},
                               {"identified", c.identified},
                               {"recalled", c.recalled}};
  }
  table += "\n";
  return out;
}

json EvaluationJson(const PoseEvaluation& ev, json per_model, json failures, json per_object) {
  return {{"objects", ev.objects},
          {"identified", ev.identified},
          {"recalled_mssd_0.1d", ev.recalled},
          {"identification_accuracy", static_cast<double>(ev.identified) / std::max(ev.objects, 1)},
          {"recall", static_cast<double>(ev.recalled) / std::max(ev.objects, 1)},
          {"visible_share", kVisibleShare},
          {"visible_objects", ev.visible_objects},
          {"visible_recalled", ev.visible_recalled},
          {"visible_recall",
           static_cast<double>(ev.visible_recalled) / std::max(ev.visible_objects, 1)},
          {"median_rotation_deg", ev.median_rotation_deg},
          {"median_translation_mm", ev.median_translation_mm},
          {"mean_add_mm", ev.mean_add_mm},
          {"mean_adds_mm", ev.mean_adds_mm},
          {"mean_mssd_mm", ev.mean_mssd_mm},
          {"per_model", std::move(per_model)},
          {"failures", std::move(failures)},
          {"per_object", std::move(per_object)}};
}

}  // namespace

PoseEvaluation EvaluatePoses(const std::string& dataset_dir, const std::string& results_dir,
                             const std::string& split) {
  const Models models = datasets::ReadBopModels((fs::path(dataset_dir) / "models").string());
  PoseEvaluation ev;
  ErrorGeometries geometries;
  PooledErrors pooled;
  json per_object = json::array(), failures = json::array();
  for (const datasets::BopImage& image : datasets::ListBopImages(dataset_dir, split).images) {
    std::vector<datasets::GroundTruth> truth;
    try {
      truth = datasets::ReadBopGroundTruth(image.scene_dir, image.im_id);
    } catch (const core::InputError& e) {  // that image's evaluation only
      failures.push_back({{"image", image.name()}, {"error", e.what()}});
      continue;
    }
    const auto estimates =
        ReadEstimates(fs::path(results_dir) / "scenes" / (image.name() + ".json"));
    EvaluateImage(image.name(), truth, estimates, models, geometries, ev, pooled, per_object);
  }
  Summarize(pooled, ev);
  json per_model = PerModel(per_object, models, ev.table);
  for (const auto& f : failures)
    ev.table += "  not evaluated " + f.at("image").get<std::string>() + ": " +
                f.at("error").get<std::string>() + "\n";
  datasets::WriteJsonFile((fs::path(results_dir) / "evaluation.json").string(),
                          EvaluationJson(ev, per_model, failures, per_object));
  return ev;
}

}  // namespace stablegrasp::evaluation
