#include "evaluation/grasps.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <optional>
#include <set>

#include "geometry/primitives.h"
#include "core/error.h"
#include "core/stats.h"
#include "datasets/json_io.h"
#include "geometry/mass_properties.h"
#include "geometry/raycaster.h"

namespace stablegrasp::evaluation {
namespace {

using nlohmann::json;
constexpr auto Vec = datasets::VectorToJson;

Eigen::Vector3d VecFromJson(const json& j) {
  return {j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>()};
}

}  // namespace

TrueGraspScene::TrueGraspScene(const std::vector<datasets::GroundTruth>& truth,
                               const std::map<int, TrueModel>& models,
                               const std::optional<geometry::Belt>& belt, double table_height,
                               const core::Pose& X_CK, const std::vector<int>& picked)
    : caster_(std::make_unique<geometry::Raycaster>()) {
  scene_.access.scene = caster_.get();
  auto add_support = [&](const core::TriangleMesh& mesh, const core::Pose& X) {
    scene_.access.belt_geometries.push_back(caster_->Add(mesh, X));
    scene_.center_of_mass.emplace_back();
    truth_of_geometry_.push_back(-1);
  };
  if (belt) {
    for (const core::TriangleMesh& m : geometry::BeltMeshes(*belt))
      add_support(m, core::Pose::Identity());
    scene_.access.belt_height = 0;
  } else {
    core::Pose X = core::Pose::Identity();
    X.translation().z() = table_height - 0.005;
    add_support(geometry::MakeBox({6.0, 6.0, 0.01}), X);
    scene_.access.belt_height = table_height;
  }
  for (size_t i = 0; i < truth.size(); ++i) {
    if (std::find(picked.begin(), picked.end(), static_cast<int>(i)) != picked.end()) continue;
    const auto it = models.find(truth[i].obj_id);
    if (it == models.end() || it->second.mesh == nullptr) {
      ++missing_;
      continue;
    }
    const core::Pose X_CO = truth[i].X_CO ? *truth[i].X_CO : X_CK * truth[i].X_KO;
    caster_->Add(*it->second.mesh, X_CO);
    scene_.center_of_mass.emplace_back(X_CO * it->second.center_of_mass_O);
    truth_of_geometry_.push_back(static_cast<int>(i));
    ++objects_;
  }
  caster_->Commit();
}

int TrueGraspScene::TruthIndex(int geometry) const {
  return geometry >= 0 && static_cast<size_t>(geometry) < truth_of_geometry_.size()
             ? truth_of_geometry_[static_cast<size_t>(geometry)]
             : -1;
}

std::optional<PlannedGrasp> PlannedGraspFromJson(const json& o) {
  if (!o.contains("contacts") || !o.at("contacts").contains("C") || !o.contains("grasp") ||
      o.at("grasp").is_null())
    return std::nullopt;
  try {
    const json& c = o.at("contacts").at("C");
    const json& g = o.at("grasp");
    PlannedGrasp p;
    const Eigen::Index n = static_cast<Eigen::Index>(c.size());
    if (n == 0) return std::nullopt;
    p.contacts_C.positions.resize(3, n);
    p.contacts_C.normals.resize(3, n);
    p.free_path_C.resize(3, n);
    for (Eigen::Index i = 0; i < n; ++i) {
      const json& k = c.at(static_cast<size_t>(i));
      p.contacts_C.positions.col(i) = VecFromJson(k.at("position"));
      p.contacts_C.normals.col(i) = VecFromJson(k.at("normal"));
      p.free_path_C.col(i) = -VecFromJson(k.at("approach"));
      if (!p.contacts_C.positions.col(i).allFinite() ||
          !(p.contacts_C.normals.col(i).norm() > 1e-9) || !(p.free_path_C.col(i).norm() > 1e-9))
        throw core::InputError("malformed grasp in a scene JSON: contact " + std::to_string(i) +
                               " has a non-finite position or a zero normal or approach");
    }
    p.ssm = g.at("ssm").get<double>();
    p.grasped = o.value("grasped", false);
    p.pick_pass = datasets::IntOr(o, "pick_pass", 0);
    if (p.pick_pass < 0)
      throw core::InputError("malformed grasp in a scene JSON: negative pick_pass");
    p.params.mu = g.at("mu").get<double>();
    p.params.cone_edges = g.value("cone_edges", 8);
    p.params.torque_scale = g.value("torque_scale", 0.0);
    p.params.min_epsilon = g.value("min_epsilon", 1e-4);
    if (g.contains("gravity")) p.params.gravity = VecFromJson(g.at("gravity"));
    const json& a = o.at("accessibility");
    p.params.landing.radius = a.at("fingertip_radius").get<double>();
    p.params.landing.approach_distance = a.at("approach_distance").get<double>();
    return p;
  } catch (const json::exception& e) {
    throw core::InputError(std::string("malformed grasp in a scene JSON: ") + e.what());
  }
}

GraspAtTruth EvaluateGraspAtTruth(const TrueGraspScene& truth, const PlannedGrasp& grasp,
                                  double min_ssm_share) {
  GraspAtTruth out;
  out.check = grasp::CheckGraspHolds(truth.scene(), grasp.contacts_C, grasp.free_path_C, grasp.ssm,
                                     grasp.params);
  out.truth_index = truth.TruthIndex(out.check.object);
  out.robust = out.check.holds && out.check.ssm_kept >= min_ssm_share;
  out.pick_pass = grasp.pick_pass;
  return out;
}

void AddPicked(const std::vector<GraspAtTruth>& evaluated, const std::vector<bool>& accepted,
               std::vector<int>& picked) {
  for (size_t i = 0; i < evaluated.size(); ++i)
    if (accepted[i] && evaluated[i].check.holds && evaluated[i].truth_index >= 0 &&
        std::find(picked.begin(), picked.end(), evaluated[i].truth_index) == picked.end())
      picked.push_back(evaluated[i].truth_index);
}

json GraspAtTruthToJson(const GraspAtTruth& g, const PlannedGrasp& planned) {
  const grasp::HoldCheck& h = g.check;
  json fingers = json::array();
  for (size_t i = 0; i < h.fingers.size(); ++i) {
    const grasp::FingertipLanding& f = h.fingers[i];
    json fj = {{"outcome", grasp::ToString(f.outcome)},
               {"shortfall_mm", 1e3 * f.shortfall},
               {"touched", f.geometry >= 0 ? json(f.geometry) : json(nullptr)}};
    if (f.outcome == grasp::Landing::kTouched || f.outcome == grasp::Landing::kPathBlocked) {
      const Eigen::Vector3d n0 = planned.contacts_C.normals.col(static_cast<Eigen::Index>(i));
      fj["contact"] = Vec(f.contact);
      fj["normal"] = Vec(f.normal);
      fj["normal_change_deg"] =
          std::acos(std::clamp(n0.normalized().dot(f.normal), -1.0, 1.0)) * 180 / std::numbers::pi;
      fj["patch_rays"] = f.patch_rays;
    }
    fingers.push_back(fj);
  }
  json j = {{"holds_at_truth", h.holds},
            {"accessible_at_truth", h.accessible && h.landed},
            {"landed", h.landed},
            {"truth_index", g.truth_index >= 0 ? json(g.truth_index) : json(nullptr)},
            {"robust", g.robust},
            {"pick_pass", g.pick_pass},
            {"planning_mu", planned.params.mu},
            {"fingers", fingers}};
  if (h.landed) {
    j["force_closure_at_truth"] = h.quality.force_closure;
    j["epsilon_at_truth"] = h.quality.hull.epsilon;
    j["ssm_at_truth"] = h.quality.ssm;
    j["ssm_kept"] = h.ssm_kept;
  }
  if (!h.reason.empty()) j["reason"] = h.reason;
  return j;
}

GraspAtTruth GraspAtTruthFromJson(const json& j) {
  GraspAtTruth g;
  try {
    g.check.holds = j.value("holds_at_truth", false);
    g.check.landed = j.value("landed", false);
    g.check.accessible = j.value("accessible_at_truth", false);
    g.check.ssm_kept = datasets::NumberOr(j, "ssm_kept", std::nan(""));
    g.check.quality.hull.epsilon = datasets::NumberOr(j, "epsilon_at_truth", std::nan(""));
    g.check.reason = j.value("reason", std::string());
    g.truth_index = j.contains("truth_index") && j.at("truth_index").is_number_integer()
                        ? j.at("truth_index").get<int>()
                        : -1;
    g.robust = j.value("robust", false);
    g.pick_pass = datasets::IntOr(j, "pick_pass", 0);
  } catch (const json::exception& e) {  // a field of another type (tests/fuzz/fuzz_results)
    throw core::InputError(std::string("malformed at_truth in a scene JSON: ") + e.what());
  }
  return g;
}

namespace {

/// The kind of a reason: each number after "finger " replaced by N and the parenthesised details
/// left out ("finger 2 met another object first" and "... (SSM -1.08 mm)" tally by kind); an
/// empty one reads "no reason given".
std::string ReasonKind(const std::string& reason) {
  std::string out;
  int depth = 0;
  for (size_t i = 0; i < reason.size(); ++i) {
    const char c = reason[i];
    if (c == '(') ++depth;
    if (depth == 0) {
      out += c;
      if (out.size() >= 7 && out.compare(out.size() - 7, 7, "finger ") == 0 &&
          i + 1 < reason.size() && std::isdigit(static_cast<unsigned char>(reason[i + 1]))) {
        out += 'N';
        while (i + 1 < reason.size() && std::isdigit(static_cast<unsigned char>(reason[i + 1])))
          ++i;
      }
    }
    if (c == ')' && depth > 0) --depth;
  }
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out.empty() ? "no reason given" : out;
}

}  // namespace

namespace {

/// The posed model of truth object i, or nothing without a model.
std::optional<std::pair<const core::TriangleMesh*, core::Pose>> TrueMesh(
    const std::vector<datasets::GroundTruth>& truth, const std::map<int, TrueModel>& models,
    const core::Pose& X_CK, size_t i) {
  const auto it = models.find(truth[i].obj_id);
  if (it == models.end() || it->second.mesh == nullptr) return std::nullopt;
  return std::pair{it->second.mesh, truth[i].X_CO ? *truth[i].X_CO : X_CK * truth[i].X_KO};
}

}  // namespace

std::vector<int> TopLayer(const std::vector<datasets::GroundTruth>& truth,
                          const std::map<int, TrueModel>& models, const core::Pose& X_CK) {
  std::vector<int> top;
  for (size_t i = 0; i < truth.size(); ++i) {
    const auto self = TrueMesh(truth, models, X_CK, i);
    if (!self) continue;
    geometry::Raycaster others;
    for (size_t j = 0; j < truth.size(); ++j)
      if (const auto other = TrueMesh(truth, models, X_CK, j); other && j != i)
        others.Add(*other->first, other->second);
    others.Commit();
    const core::TriangleMesh& mesh = *self->first;
    std::vector<Eigen::Vector3f> starts;
    for (Eigen::Index f = 0; f < mesh.faces.cols(); ++f) {
      const Eigen::Vector3d a = self->second * mesh.vertices.col(mesh.faces(0, f)),
                            b = self->second * mesh.vertices.col(mesh.faces(1, f)),
                            c = self->second * mesh.vertices.col(mesh.faces(2, f));
      if ((b - a).cross(c - a).normalized().z() > 0.3)
        starts.push_back(((a + b + c) / 3 + Eigen::Vector3d(0, 0, 1e-4)).cast<float>());
    }
    if (starts.empty()) continue;
    Eigen::Matrix3Xf origins(3, static_cast<Eigen::Index>(starts.size())),
        up(3, static_cast<Eigen::Index>(starts.size()));
    for (size_t k = 0; k < starts.size(); ++k) origins.col(static_cast<Eigen::Index>(k)) = starts[k];
    up.colwise() = Eigen::Vector3f::UnitZ();
    std::vector<geometry::RayHit> hits;
    others.Cast(origins, up, hits);
    const auto covered = std::count_if(hits.begin(), hits.end(),
                                       [](const geometry::RayHit& h) { return h.geometry >= 0; });
    if (covered < 0.05 * static_cast<double>(hits.size())) top.push_back(static_cast<int>(i));
  }
  return top;
}

void GraspTruthTally::AddImage(int truth_objects, const std::vector<GraspAtTruth>& accepted,
                               const std::vector<int>& top) {
  ground_truth_objects += truth_objects;
  std::set<int> held_set, first_pass_set, accessible_set, robust_set;
  for (const GraspAtTruth& g : accepted) {
    ++grasps;
    if (g.check.landed) {
      ssm_kept.push_back(g.check.ssm_kept);
      epsilon.push_back(g.check.quality.hull.epsilon);
    }
    if (g.truth_index < 0) continue;
    if (g.check.accessible && g.check.landed) accessible_set.insert(g.truth_index);
    if (g.check.holds) held_set.insert(g.truth_index);
    if (g.check.holds && g.pick_pass == 0) first_pass_set.insert(g.truth_index);
    if (g.robust) robust_set.insert(g.truth_index);
  }
  for (int t = 0; t < truth_objects; ++t) {
    if (held_set.count(t) > 0) continue;
    const auto first = std::find_if(accepted.begin(), accepted.end(),
                                    [&](const GraspAtTruth& g) { return g.truth_index == t; });
    ++not_held[first == accepted.end() ? "no accepted grasp" : ReasonKind(first->check.reason)];
  }
  off_truth += static_cast<int>(std::count_if(
      accepted.begin(), accepted.end(), [](const GraspAtTruth& g) { return g.truth_index < 0; }));
  held += static_cast<int>(held_set.size());
  top_layer += static_cast<int>(top.size());
  for (const int t : top) top_layer_held += held_set.count(t) > 0 ? 1 : 0;
  held_first_pass += static_cast<int>(first_pass_set.size());
  accessible += static_cast<int>(accessible_set.size());
  robust += static_cast<int>(robust_set.size());
}

json GraspTruthTally::ToJson() const {
  auto share = [&](int k) {
    return ground_truth_objects > 0 ? json(static_cast<double>(k) / ground_truth_objects)
                                    : json(nullptr);
  };
  auto median = [](const std::vector<double>& v) {
    return v.empty() ? json(nullptr) : json(core::Median(v));
  };
  return {{"ground_truth_objects", ground_truth_objects},
          {"grasps_evaluated", grasps},
          {"holds_at_truth", held},
          {"holds_at_truth_share", share(held)},
          {"holds_at_truth_first_pass", held_first_pass},
          {"holds_at_truth_first_pass_share", share(held_first_pass)},
          {"accessible_at_truth", accessible},
          {"accessible_at_truth_share", share(accessible)},
          {"robust", robust},
          {"robust_share", share(robust)},
          {"median_ssm_kept", median(ssm_kept)},
          {"median_epsilon_at_truth", median(epsilon)},
          {"truth_objects_without_model", without_model},
          {"not_held", not_held},
          {"accepted_grasps_off_truth", off_truth},
          {"top_layer_objects", top_layer},
          {"top_layer_held", top_layer_held},
          {"top_layer_held_share",
           top_layer > 0 ? json(static_cast<double>(top_layer_held) / top_layer) : json(nullptr)}};
}

std::string GraspTruthTally::Line() const {
  if (ground_truth_objects == 0) return "";
  const double n = ground_truth_objects;
  char buf[400];
  std::snprintf(buf, sizeof(buf),
                "at the truth (fingertips landed on the true scene): %d of %d ground-truth objects "
                "(%.1f %%) held, %d (%.1f %%) reached with nothing in the way, %d (%.1f %%) "
                "robust; median SSM kept %.2f\n",
                held, ground_truth_objects, 100 * held / n, accessible, 100 * accessible / n,
                robust, 100 * robust / n, ssm_kept.empty() ? std::nan("") : core::Median(ssm_kept));
  std::string out = buf;
  if (held_first_pass != held)
    out += "  " + std::to_string(held_first_pass) + " of them held by grasps planned on the scan " +
           "as it is, " + std::to_string(held - held_first_pass) +
           " once the products grasped before them are picked\n";
  if (top_layer > 0 && top_layer < ground_truth_objects)
    out += "  top layer (nothing rests on them): " + std::to_string(top_layer_held) + " of " +
           std::to_string(top_layer) + " held\n";
  if (without_model > 0)
    out += "  " + std::to_string(without_model) +
           " ground-truth objects have no model: left out of the true scene (fingers may pass "
           "through them)\n";
  // Why the others are not held, most common first (summary.json at_truth.not_held has all).
  std::vector<std::pair<int, std::string>> causes;
  for (const auto& [why, count] : not_held) causes.emplace_back(-count, why);
  std::sort(causes.begin(), causes.end());
  for (size_t k = 0; k < causes.size() && k < 5; ++k)
    out += "  not held, " + std::to_string(-causes[k].first) + ": " + causes[k].second + "\n";
  return out;
}

namespace {

/// The table height a result JSON's support plane gives (0 without one).
double TableHeight(const json& r) {
  if (!r.contains("belt") || !r.at("belt").contains("plane")) return 0;
  const json& pl = r.at("belt").at("plane");
  core::ThrowInputErrorUnless(std::abs(pl.at(2).get<double>()) > 1e-6,
                              "the result's support plane is vertical");
  return -pl.at(3).get<double>() / pl.at(2).get<double>();
}

int MissingModels(const std::vector<datasets::GroundTruth>& truth,
                  const std::map<int, TrueModel>& models) {
  int missing = 0;
  for (const datasets::GroundTruth& g : truth) {
    const auto it = models.find(g.obj_id);
    missing += it == models.end() || it->second.mesh == nullptr ? 1 : 0;
  }
  return missing;
}

/// The planned grasps of a result JSON with three contacts or more.
std::vector<ObjectAtTruth> PlannedGrasps(const json& r) {
  std::vector<ObjectAtTruth> out;
  if (!r.contains("objects")) return out;
  for (size_t o = 0; o < r.at("objects").size(); ++o)
    if (auto g = PlannedGraspFromJson(r.at("objects")[o]); g && g->contacts_C.size() >= 3)
      out.push_back({o, std::move(*g), std::nullopt, ""});
  return out;
}

}  // namespace

ImageAtTruth EvaluateImageGrasps(const json& r, const std::vector<datasets::GroundTruth>& truth,
                                 const std::map<int, TrueModel>& models,
                                 const std::optional<geometry::Belt>& belt, double min_ssm_share) {
  ImageAtTruth out;
  out.grasps = PlannedGrasps(r);
  out.missing_models = MissingModels(truth, models);
  if (out.grasps.empty()) return out;
  const double table = TableHeight(r);
  const core::Pose X_CK =
      r.contains("X_CK") ? datasets::PoseFromJson(r.at("X_CK")) : core::Pose::Identity();
  int passes = 0;
  for (const ObjectAtTruth& g : out.grasps) passes = std::max(passes, g.planned.pick_pass + 1);
  std::vector<int> picked;
  for (int pass = 0; pass < passes; ++pass) {
    const TrueGraspScene scene(truth, models, belt, table, X_CK, picked);
    std::vector<GraspAtTruth> evaluated;
    std::vector<bool> grasped;
    for (ObjectAtTruth& g : out.grasps) {
      if (g.planned.pick_pass != pass) continue;
      try {
        g.at_truth = EvaluateGraspAtTruth(scene, g.planned, min_ssm_share);
      } catch (const core::InputError& e) {  // this grasp only
        g.error = e.what();
        continue;
      }
      if (g.planned.grasped) out.accepted.push_back(*g.at_truth);
      evaluated.push_back(*g.at_truth);
      grasped.push_back(g.planned.grasped);
    }
    AddPicked(evaluated, grasped, picked);
  }
  return out;
}

namespace {

/// Every object's record for evaluation.json's "per_object", and its failures.
void AddRecords(const std::string& image, const ImageAtTruth& at, json& per_object,
                json& failures) {
  for (const ObjectAtTruth& g : at.grasps) {
    if (!g.at_truth) {
      failures.push_back({{"image", image}, {"object", g.object}, {"error", g.error}});
      continue;
    }
    json record = GraspAtTruthToJson(*g.at_truth, g.planned);
    record["image"] = image;
    record["object"] = g.object;
    record["grasped"] = g.planned.grasped;
    per_object.push_back(record);
  }
}

std::map<int, TrueModel> TrueModelsOf(const std::map<int, geometry::ProductModel>& models) {
  std::map<int, TrueModel> out;
  for (const auto& [id, m] : models)
    out[id] = {&m.mesh, geometry::ComputeMassProperties(m.mesh).center_of_mass};
  return out;
}

}  // namespace

GraspEvaluation EvaluateGrasps(const std::string& dataset_dir, const std::string& results_dir,
                               const std::string& split, double min_ssm_share) {
  namespace fs = std::filesystem;
  GraspEvaluation ev;
  const auto models = datasets::ReadBopModels((fs::path(dataset_dir) / "models").string());
  const std::map<int, TrueModel> true_models = TrueModelsOf(models);
  json per_object = json::array(), failures = json::array();
  for (const datasets::BopImage& image : datasets::ListBopImages(dataset_dir, split).images) {
    const fs::path result = fs::path(results_dir) / "scenes" / (image.name() + ".json");
    if (!fs::exists(result)) continue;
    try {
      const json r = datasets::ReadJsonFile(result.string());
      if (!r.contains("objects")) continue;
      const std::vector<datasets::GroundTruth> truth =
          datasets::ReadBopGroundTruth(image.scene_dir, image.im_id);
      const std::optional<datasets::CellInfo> cell = datasets::ReadCellInfo(image.scene_dir);
      const ImageAtTruth at = EvaluateImageGrasps(
          r, truth, true_models, cell ? std::optional<geometry::Belt>(cell->belt) : std::nullopt,
          min_ssm_share);
      const core::Pose X_CK =
          r.contains("X_CK") ? datasets::PoseFromJson(r.at("X_CK")) : core::Pose::Identity();
      ev.tally.AddImage(static_cast<int>(truth.size()), at.accepted,
                        TopLayer(truth, true_models, X_CK));
      ev.tally.without_model += at.missing_models;
      if (at.grasps.empty()) continue;  // its true objects count all the same, as in `run`
      AddRecords(image.name(), at, per_object, failures);
      ++ev.images;
    } catch (const core::InputError& e) {  // that image's evaluation only
      failures.push_back({{"image", image.name()}, {"error", e.what()}});
    } catch (const json::exception& e) {
      failures.push_back(
          {{"image", image.name()}, {"error", std::string("malformed: ") + e.what()}});
    }
  }
  if (ev.images == 0 && failures.empty()) return ev;
  ev.table = ev.tally.Line();
  for (const auto& f : failures)
    ev.table += "  grasps not evaluated " + f.at("image").get<std::string>() + ": " +
                f.at("error").get<std::string>() + "\n";
  const fs::path file = fs::path(results_dir) / "evaluation.json";
  json out = fs::exists(file) ? datasets::ReadJsonFile(file.string()) : json::object();
  json grasps = ev.tally.ToJson();
  grasps["images"] = ev.images;
  grasps["failures"] = failures;
  grasps["per_object"] = per_object;
  out["grasps"] = grasps;
  datasets::WriteJsonFile(file.string(), out);
  return ev;
}

}  // namespace stablegrasp::evaluation
