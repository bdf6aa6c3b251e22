#include "evaluation/run_truth.h"

#include <tuple>
#include <vector>

#include "core/error.h"
#include "core/process.h"
#include "datasets/bop.h"
#include "datasets/json_io.h"
#include "evaluation/pose_errors.h"

namespace stablegrasp::evaluation {
namespace {

using nlohmann::json;

core::Pose TruePose(const datasets::GroundTruth& g, const core::Pose& X_CK) {
  return g.X_CO ? *g.X_CO : X_CK * g.X_KO;
}

/// Per object of the JSON, the ground-truth index it is paired with (-1: none): estimates and
/// true objects of the same model within half its diameter, one to one, nearest first.
std::vector<int> PairWithTruth(const json& objects, const std::vector<datasets::GroundTruth>& truth,
                               const TruthModels& models, const core::Pose& X_CK) {
  std::vector<std::tuple<double, size_t, size_t>> pairs;
  for (size_t o = 0; o < objects.size(); ++o) {
    const json& object = objects[o];
    if (!object.value("found", false)) continue;
    const int obj_id = datasets::IntOf(object.at("obj_id"));
    const auto model = models.poses.find(obj_id);
    if (model == models.poses.end()) continue;
    const core::Pose X_CO = datasets::PoseFromJson(object.at("X_CO"));
    for (size_t g = 0; g < truth.size(); ++g) {
      if (truth[g].obj_id != obj_id) continue;
      const double d = (TruePose(truth[g], X_CK).translation() - X_CO.translation()).norm();
      if (d < 0.5 * model->second.diameter) pairs.emplace_back(d, o, g);
    }
  }
  return PairNearestFirst(std::move(pairs), objects.size(), truth.size());
}

void AddPoseErrors(json& objects, const std::vector<datasets::GroundTruth>& truth,
                   const TruthModels& models, const core::Pose& X_CK) {
  const std::vector<int> paired = PairWithTruth(objects, truth, models, X_CK);
  for (size_t o = 0; o < objects.size(); ++o) {
    if (paired[o] < 0) continue;
    const PoseModel& m = models.poses.at(datasets::IntOf(objects[o].at("obj_id")));
    const PoseErrors e =
        ComparePoses(m.error_points, m.symmetry, datasets::PoseFromJson(objects[o].at("X_CO")),
                     TruePose(truth[static_cast<size_t>(paired[o])], X_CK));
    objects[o]["pose_error"] = {{"rotation_deg", e.rotation_deg},
                                {"translation_mm", e.translation_mm},
                                {"mssd_mm", e.mssd_mm}};
  }
}

void AddGraspsAtTruth(json& image, const std::vector<datasets::GroundTruth>& truth,
                      const std::optional<geometry::Belt>& belt, const TruthModels& models,
                      double min_ssm_share) {
  const ImageAtTruth at = EvaluateImageGrasps(image, truth, models.scene, belt, min_ssm_share);
  json& objects = image["objects"];
  for (const ObjectAtTruth& g : at.grasps)
    if (g.at_truth)
      objects[g.object]["at_truth"] = GraspAtTruthToJson(*g.at_truth, g.planned);
    else
      objects[g.object]["at_truth_error"] = g.error;
  image["truth_objects_without_model"] = at.missing_models;
}

}  // namespace

void EvaluateRunImage(json& image, const std::string& scene_dir, int im_id,
                      const std::optional<geometry::Belt>& belt, const TruthModels& models,
                      double min_ssm_share) {
  const auto start = core::Clock::now();
  std::vector<datasets::GroundTruth> truth;
  try {
    truth = datasets::ReadBopGroundTruth(scene_dir, im_id);
  } catch (const core::InputError& e) {  // the truth is unusable: the results stand
    image["ground_truth_error"] = e.what();
  }
  image["ground_truth_objects"] = truth.size();
  image["truth_objects_without_model"] = 0;
  if (truth.empty() || !image.contains("objects")) return;
  const core::Pose X_CK =
      image.contains("X_CK") ? datasets::PoseFromJson(image.at("X_CK")) : core::Pose::Identity();
  AddPoseErrors(image["objects"], truth, models, X_CK);
  AddGraspsAtTruth(image, truth, belt, models, min_ssm_share);
  image["top_layer_truth"] = TopLayer(truth, models.scene, X_CK);
  image["timings_ms"]["evaluate_at_truth"] = core::MillisecondsSince(start);
}

}  // namespace stablegrasp::evaluation
