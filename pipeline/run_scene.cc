// run's stages for one image (RunImage): the cell frame and localization, the image's report
// head, the Embree scene of each pick pass, every product planned over the passes, the overlay.

#include <filesystem>

#include "core/error.h"
#include "core/process.h"
#include "datasets/bop.h"
#include "datasets/json_io.h"
#include "datasets/label_png.h"
#include "geometry/primitives.h"
#include "pipeline/figures.h"
#include "pipeline/run_stages.h"
#include "pipeline/segment.h"

namespace stablegrasp::pipeline {
namespace {

namespace fs = std::filesystem;
using core::Clock;
using nlohmann::json;
constexpr auto Ms = core::MillisecondsSince;

core::Pose Translation(const Eigen::Vector3d& t) {
  core::Pose X = core::Pose::Identity();
  X.translation() = t;
  return X;
}

/// The image's report before its products: the cell frame, the robot frame, the belt and the
/// segments (and their label image).
void ReportHead(const FramedLocalization& framed, const std::optional<core::Pose>& X_RC,
                const std::string& label_path, json& j) {
  j["calibration"] = framed.cell.report;
  j["X_CK"] = datasets::PoseToJson(framed.cell.X_CK);
  j["robot_frame"] = X_RC ? json("R (robot base X_RC given)")
                          : json("R = C: no robot base given (pass --cell with X_RC)");
  j["X_RC"] = datasets::PoseToJson(X_RC.value_or(core::Pose::Identity()));
  const perception::Segmentation& seg = framed.localization.segmentation;
  j["belt"] = {{"found", seg.belt_found},
               {"plane", {seg.plane[0], seg.plane[1], seg.plane[2], seg.plane[3]}}};
  if (!seg.belt_found) throw core::InputError(seg.reason);
  if (!seg.reason.empty()) j["segmentation"] = seg.reason;
  j["segments"] = SegmentsToJson(seg);
  datasets::WriteLabelPng(label_path, perception::ClusterLabels(seg));
}

/// The belt's surface and rails from the cell's configuration, where it is; without one, a
/// table (the plane only).
struct Support {
  std::vector<core::TriangleMesh> meshes;
  core::Pose pose{core::Pose::Identity()};
};
Support SupportOf(const datasets::SceneView& view, double belt_height) {
  Support s;
  s.meshes = view.cell ? geometry::BeltMeshes(view.cell->belt)
                       : std::vector<core::TriangleMesh>{geometry::MakeBox({6.0, 6.0, 0.01})};
  s.pose = Translation({0, 0, belt_height - (view.cell ? 0.0 : 0.005)});
  return s;
}

/// The Embree scene of a pick pass into `caster`: belt, rails and every product not picked yet,
/// as registered (a model-free product as the box from its visible points down to the belt).
/// Returns the geometry id of each product (-1: not in it); the belt's ids go to `access`.
std::vector<int> BuildPassScene(const SceneLocalization& loc, const RunModels& models,
                                const Support& support, const std::vector<bool>& picked,
                                geometry::Raycaster& caster, grasp::AccessScene& access) {
  access.belt_geometries.clear();
  for (const auto& mesh : support.meshes)
    access.belt_geometries.push_back(caster.Add(mesh, support.pose));
  std::vector<int> geometry(loc.objects.size(), -1);
  for (size_t o = 0; o < loc.objects.size(); ++o) {
    if (picked[o]) continue;
    const registration::PriorRegistration& r = loc.objects[o].registration;
    if (r.found) {
      geometry[o] =
          caster.Add(models.loaded.prepared[static_cast<size_t>(r.model)].model.mesh, r.X_CO);
    } else if (loc.objects[o].parts == 1) {
      const perception::Cloud& c =
          loc.segmentation.clusters[static_cast<size_t>(loc.objects[o].cluster)];
      Eigen::Vector3d lo = c.points.rowwise().minCoeff(), hi = c.points.rowwise().maxCoeff();
      lo.z() = access.belt_height;
      // The proxy stays just inside the visible points, so their own rays leave it.
      const Eigen::Vector3d size = (hi - lo).cwiseMax(0.002) - Eigen::Vector3d(0.002, 0.002, 0.002);
      geometry[o] = caster.Add(geometry::MakeBox(size.cwiseMax(0.001)),
                               Translation(0.5 * (lo + hi) - Eigen::Vector3d(0, 0, 0.001)));
    }
  }
  caster.Commit();
  return geometry;
}

/// Every product's grasp over the pick passes, and the stages' times.
struct ImageGrasps {
  std::vector<json> objects;
  std::vector<ObjectGrasp> grasps;
  double access_ms{0}, plan_ms{0}, embree_ms{0};
};

/// One product planned in pass `pass`; a planning error costs this product only.
void PlanInPass(const PlanningScene& scene, const SceneLocalization& loc, size_t o, int pass,
                int geometry, const std::string& name, ImageGrasps& out) {
  const RunParams& p = scene.params;
  const perception::Cloud& cluster =
      loc.segmentation.clusters[static_cast<size_t>(loc.objects[o].cluster)];
  const std::string figure =
      p.figures
          ? (fs::path(p.out_dir) / "figures" / (name + "_object" + std::to_string(o) + "_top.png"))
                .string()
          : std::string();
  ObjectGrasp g;
  try {
    g = PlanObject(scene, loc.objects[o], cluster, geometry, figure);
  } catch (const core::InputError& e) {  // this object only: the others go on
    g = {LocalizedObjectToJson(loc.objects[o], scene.models.library, scene.X_CK), false, 0, {}};
    g.json["grasped"] = false;
    g.json["grasp"] = nullptr;
    g.json["grasp_reason"] = std::string("planning failed: ") + e.what();
  }
  g.json["pick_pass"] = pass;
  if (g.json.contains("timings_ms")) {
    out.access_ms += g.json.at("timings_ms").value("accessibility", 0.0);
    out.plan_ms += g.json.at("timings_ms").value("plan", 0.0);
  }
  out.objects[o] = g.json;
  out.grasps[o] = std::move(g);
}

/// Pick passes: pass 0 plans every product on the scan as it is; each pass after it takes the
/// products grasped so far off the belt and plans the others again, while that helps.
ImageGrasps PlanPasses(PlanningScene& scene, const SceneLocalization& loc, const Support& support,
                       const std::string& name) {
  const size_t n = loc.objects.size();
  ImageGrasps out;
  out.objects.resize(n);
  out.grasps.resize(n);
  auto build_start = Clock::now();
  geometry::Raycaster caster;  // pass 0's: every product, also the depth's explanation
  std::vector<bool> picked(n, false);
  std::vector<int> geometry = BuildPassScene(loc, scene.models, support, picked, caster, scene.access);
  scene.access.scene = &caster;
  scene.depth_scene = &caster;
  out.embree_ms = Ms(build_start);
  for (size_t o = 0; o < n; ++o) PlanInPass(scene, loc, o, 0, geometry[o], name, out);
  for (int pass = 1; pass < scene.params.pick_passes; ++pass) {
    bool more = false;
    for (size_t o = 0; o < n; ++o)
      if (out.grasps[o].grasped && !picked[o]) picked[o] = more = true;
    std::vector<size_t> again;
    for (size_t o = 0; o < n; ++o)
      if (!out.grasps[o].grasped && out.grasps[o].nodes > 0) again.push_back(o);
    if (!more || again.empty()) break;
    build_start = Clock::now();
    geometry::Raycaster pass_caster;
    geometry = BuildPassScene(loc, scene.models, support, picked, pass_caster, scene.access);
    scene.access.scene = &pass_caster;
    out.embree_ms += Ms(build_start);
    json before = json::array();
    for (size_t o = 0; o < n; ++o)
      if (picked[o]) before.push_back(o);
    for (const size_t o : again) {
      PlanInPass(scene, loc, o, pass, geometry[o], name, out);
      out.objects[o]["picked_before"] = before;
    }
    scene.access.scene = &caster;
  }
  return out;
}

/// The scan's grey image with every product's contacts (DrawSceneOverlay).
void DrawOverlay(const datasets::SceneView& view, const core::Pose& X_CK, const ImageGrasps& g,
                 const std::string& path, json& j) {
  std::vector<OverlayObject> overlay;
  for (const ObjectGrasp& o : g.grasps)
    if (o.overlay) overlay.push_back(*o.overlay);
  DrawSceneOverlay(view.gray, view.camera, X_CK, overlay, path);
  j["overlay"] = fs::path(path).filename().string();
}

}  // namespace

std::optional<geometry::Belt> RunImage(const datasets::BopImage& image, const RunModels& models,
                                       const RunParams& p, const CellFrameParams& frame,
                                       const std::optional<core::Pose>& X_RC, json& j) {
  const auto start = Clock::now();
  const std::string name = image.name();
  const datasets::SceneView view = datasets::ReadBopScene(image.scene_dir, image.im_id);
  json timings;
  timings["load"] = Ms(start);
  // The cell frame (the tags by default), then localization in it; a dataset's world that shows
  // no level support plane falls back to the measured plane, as in `localize`.
  const FramedLocalization framed =
      LocalizeInCellFrame(view, frame, models.library, p.localize);
  const SceneLocalization& loc = framed.localization;
  timings["calibrate"] = framed.frame_ms;
  timings["segment"] = loc.segment_ms;
  timings["register"] = loc.register_ms;
  timings["register_work"] = loc.work_ms;
  if (loc.wall_cap_hit) j["wall_clock_cap"] = true;
  ReportHead(framed, X_RC, (fs::path(p.out_dir) / "labels" / (name + ".png")).string(), j);
  const double belt_height = -loc.segmentation.plane.w() / loc.segmentation.plane.z();
  const Support support = SupportOf(view, belt_height);
  PlanningScene scene{view, models, p, {}, nullptr, support.meshes, support.pose,
                      framed.cell.X_CK, X_RC.value_or(core::Pose::Identity())};
  scene.access.belt_height = belt_height;
  const ImageGrasps grasps = PlanPasses(scene, loc, support, name);
  timings["embree_scene"] = grasps.embree_ms;
  timings["accessibility"] = grasps.access_ms;
  timings["plan"] = grasps.plan_ms;
  if (p.figures && !view.gray.data.empty()) {
    const auto fig_start = Clock::now();
    DrawOverlay(view, framed.cell.X_CK, grasps,
                (fs::path(p.out_dir) / "figures" / (name + "_overlay.png")).string(), j);
    timings["overlay"] = Ms(fig_start);
  }
  timings["total"] = Ms(start);
  j["objects"] = json(grasps.objects);
  j["timings_ms"] = timings;
  j["ok"] = true;
  return view.cell ? std::optional<geometry::Belt>(view.cell->belt) : std::nullopt;
}

}  // namespace stablegrasp::pipeline
