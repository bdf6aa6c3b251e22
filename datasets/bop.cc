#include "datasets/bop.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <set>

#include "core/error.h"
#include "datasets/json_io.h"
#include "datasets/limits.h"
#include "geometry/mass_properties.h"
#include "datasets/mesh_io.h"

namespace stablegrasp::datasets {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string Id6(int id) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "%06d", id);
  return buf;
}

json R9(const Eigen::Matrix3d& R) {
  json a = json::array();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) a.push_back(R(r, c));
  return a;
}
json T3mm(const Eigen::Vector3d& t) { return {1e3 * t.x(), 1e3 * t.y(), 1e3 * t.z()}; }
core::Pose PoseFromBop(const json& R, const json& t) {
  core::Pose X = core::Pose::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) X.linear()(r, c) = R.at(3 * r + c).get<double>();
    X.translation()[r] = 1e-3 * t.at(r).get<double>();
  }
  return X;
}

void WriteJson(const fs::path& path, const json& j) { WriteJsonFile(path.string(), j); }
json ReadJson(const fs::path& path) { return ReadJsonFile(path.string()); }
/// A scene file read for each of the scene's images: parsed once (ReadJsonFileCached).
std::shared_ptr<const json> ReadSceneJson(const fs::path& path) {
  return ReadJsonFileCached(path.string());
}
void WritePng(const fs::path& path, const cv::Mat& m) {
  fs::create_directories(path.parent_path());
  if (!cv::imwrite(path.string(), m))
    throw core::InputError("cannot write '" + path.string() + "'");
}

}  // namespace

void WriteBopModels(const std::string& dir, const std::vector<geometry::PreparedModel>& models) {
  const fs::path root = fs::path(dir) / "models";
  fs::create_directories(root);
  json info = json::object();
  for (size_t i = 0; i < models.size(); ++i) {
    const int id = static_cast<int>(i) + 1;
    const core::TriangleMesh& m = models[i].model.mesh;
    SaveMesh((root / ("obj_" + Id6(id) + ".ply")).string(), m, LengthUnit::kMillimetre);
    const Eigen::Vector3d lo = m.vertices.rowwise().minCoeff(),
                          hi = m.vertices.rowwise().maxCoeff();
    double diameter = 0;
    for (Eigen::Index a = 0; a < m.vertices.cols(); ++a)
      diameter = std::max(diameter,
                          (m.vertices.colwise() - m.vertices.col(a)).colwise().norm().maxCoeff());
    json entry = {{"diameter", 1e3 * diameter},    {"min_x", 1e3 * lo.x()},
                  {"min_y", 1e3 * lo.y()},         {"min_z", 1e3 * lo.z()},
                  {"size_x", 1e3 * (hi - lo).x()}, {"size_y", 1e3 * (hi - lo).y()},
                  {"size_z", 1e3 * (hi - lo).z()}, {"name", models[i].model.name}};
    const geometry::Symmetry& s = models[i].model.symmetry;
    if (s.continuous_z)
      entry["symmetries_continuous"] = json::array({{{"axis", {0, 0, 1}}, {"offset", {0, 0, 0}}}});
    if (!s.discrete.empty()) {
      json d = json::array();
      for (const auto& T : s.discrete) {
        json flat = json::array();
        for (int r = 0; r < 4; ++r)
          for (int c = 0; c < 4; ++c) flat.push_back(c == 3 && r < 3 ? 1e3 * T(r, c) : T(r, c));
        d.push_back(flat);
      }
      entry["symmetries_discrete"] = d;
    }
    info[std::to_string(id)] = entry;
  }
  WriteJson(root / "models_info.json", info);
}

void WriteBopScene(const std::string& dir, const Scene& scene, const SceneFrame& frame,
                   double depth_scale, bool world_pose) {
  const fs::path root(dir);
  const core::CameraIntrinsics& k = scene.camera;
  core::ThrowInputErrorUnless(frame.depth.width == k.width && frame.depth.height == k.height &&
                                  frame.gray.width == k.width && frame.gray.height == k.height &&
                                  frame.labels.width == k.width && frame.labels.height == k.height,
                              "WriteBopScene: the frame's images are not the camera's size");
  fs::create_directories(root);
  const core::Pose X_KC = scene.X_CK.inverse();
  json cam = {{"cam_K", R9(k.K())},
              {"depth_scale", depth_scale},
              {"width", k.width},
              {"height", k.height}};
  if (world_pose) cam["cam_R_w2c"] = R9(X_KC.linear()), cam["cam_t_w2c"] = T3mm(X_KC.translation());
  if (k.distorted()) cam["cam_dist"] = k.distortion;
  WriteJson(root / "scene_camera.json", {{"0", cam}});

  json gt = json::array(), info = json::array(), cell_objects = json::array();
  for (size_t i = 0; i < scene.objects.size(); ++i) {
    const SceneObject& o = scene.objects[i];
    const core::Pose X_KO = X_KC * o.X_CO;
    gt.push_back({{"cam_R_m2c", R9(X_KO.linear())},
                  {"cam_t_m2c", T3mm(X_KO.translation())},
                  {"obj_id", o.model + 1}});
    cv::Mat mask(k.height, k.width, CV_8UC1, cv::Scalar(0));
    int visib = 0, valid = 0, x0 = k.width, y0 = k.height, x1 = -1, y1 = -1;
    for (int y = 0; y < k.height; ++y)
      for (int x = 0; x < k.width; ++x) {
        if (frame.labels.at(x, y) != static_cast<int>(i)) continue;
        mask.at<uint8_t>(y, x) = 255;
        ++visib;
        valid += frame.depth.at(x, y) > 0 ? 1 : 0;
        x0 = std::min(x0, x), y0 = std::min(y0, y), x1 = std::max(x1, x), y1 = std::max(y1, y);
      }
    WritePng(root / "mask_visib" / ("000000_" + Id6(static_cast<int>(i)) + ".png"), mask);
    const int all = frame.px_count_all[i];
    info.push_back({{"bbox_obj", frame.bbox_obj[i]},
                    {"bbox_visib", visib > 0 ? json::array({x0, y0, x1 - x0 + 1, y1 - y0 + 1})
                                             : json::array({-1, -1, 0, 0})},
                    {"px_count_all", all},
                    {"px_count_valid", valid},
                    {"px_count_visib", visib},
                    {"visib_fract", all > 0 ? static_cast<double>(visib) / all : 0.0}});
    cell_objects.push_back(
        {{"obj_id", o.model + 1}, {"resting_pose", o.resting_pose}, {"X_CO", PoseToJson(o.X_CO)}});
  }
  WriteJson(root / "scene_gt.json", {{"0", gt}});
  WriteJson(root / "scene_gt_info.json", {{"0", info}});

  cv::Mat depth(k.height, k.width, CV_16UC1);
  for (int y = 0; y < k.height; ++y)
    for (int x = 0; x < k.width; ++x) {
      const double units = std::round(1e3 * frame.depth.at(x, y) / depth_scale);
      depth.at<uint16_t>(y, x) = static_cast<uint16_t>(std::clamp(units, 0.0, 65535.0));
    }
  WritePng(root / "depth" / "000000.png", depth);
  WritePng(root / "gray" / "000000.png",
           cv::Mat(k.height, k.width, CV_8UC1, const_cast<uint8_t*>(frame.gray.data.data())));

  const geometry::Belt& b = scene.belt;
  json cell = {{"units", "m"},
               {"board", BoardToJson(scene.board)},
               {"belt",
                {{"width", b.width},
                 {"length", b.length},
                 {"rail_height", b.rail_height},
                 {"rail_width", b.rail_width},
                 {"floor_depth", b.floor_depth}}},
               {"X_CK", PoseToJson(scene.X_CK)},
               {"objects", cell_objects}};
  if (b.bin)
    cell["bin"] = {{"width", b.bin->width},
                   {"depth", b.bin->depth},
                   {"height", b.bin->height},
                   {"wall", b.bin->wall}};
  if (world_pose) cell["world_pose_is_truth"] = true;
  WriteJson(root / "scene_cell.json", cell);
}

std::vector<GroundTruth> ReadBopGroundTruth(const std::string& dir, int im_id) {
  const fs::path root(dir);
  const std::string key = std::to_string(im_id);
  std::vector<GroundTruth> out;
  if (!fs::exists(root / "scene_gt.json")) return out;
  const auto empty = std::make_shared<const json>(json::object());
  const auto gts_file = ReadSceneJson(root / "scene_gt.json");
  const auto infos_file = fs::exists(root / "scene_gt_info.json")
                              ? ReadSceneJson(root / "scene_gt_info.json")
                              : empty;
  const auto cell_file =
      fs::exists(root / "scene_cell.json") ? ReadSceneJson(root / "scene_cell.json") : empty;
  const json &gts = *gts_file, &infos = *infos_file, &cell = *cell_file;
  try {
    if (!gts.is_object())
      throw core::InputError("malformed ground truth in '" + (root / "scene_gt.json").string() +
                             "': not a JSON object of images");
    if (!gts.contains(key)) return out;
    size_t i = 0;
    for (const auto& g : gts.at(key)) {
      GroundTruth truth;
      truth.obj_id = IntOf(g.at("obj_id"));
      truth.X_KO = PoseFromBop(g.at("cam_R_m2c"), g.at("cam_t_m2c"));
      // .at() throughout: operator[] on a const json with a missing key is undefined behaviour
      // (found by tests/fuzz/fuzz_scene).
      if (infos.is_object() && infos.contains(key) && i < infos.at(key).size())
        truth.visib_fract = infos.at(key).at(i).value("visib_fract", -1.0);
      if (cell.is_object() && cell.contains("objects") && i < cell.at("objects").size())
        truth.X_CO = PoseFromJson(cell.at("objects").at(i).at("X_CO"));
      out.push_back(truth);
      ++i;
    }
  } catch (const json::exception& e) {
    throw core::InputError("malformed ground truth in '" + (root / "scene_gt.json").string() +
                           "' (image " + key + "): " + e.what());
  }
  return out;
}

std::optional<core::Pose> ReadTrueCameraPose(const std::string& dir) {
  const fs::path file = fs::path(dir) / "scene_cell.json";
  if (!fs::exists(file)) return std::nullopt;
  const json c = ReadJson(file);
  try {
    if (!c.is_object() || !c.contains("X_CK")) return std::nullopt;
    return PoseFromJson(c.at("X_CK"));
  } catch (const json::exception& e) {
    throw core::InputError("corrupt X_CK in '" + file.string() + "': " + e.what());
  }
}

std::string BopImage::name() const { return Id6(scene_id) + "_" + Id6(im_id); }

namespace {

/// A scene or image id: a folder name or a JSON key of digits only.
std::optional<int> ParseId(const std::string& s) {
  if (s.empty() || s.size() > 9 || !std::all_of(s.begin(), s.end(), ::isdigit)) return std::nullopt;
  return std::stoi(s);
}

/// A scene folder's name (a trailing slash allowed).
std::string SceneFolderName(const std::string& scene_dir) {
  const fs::path dir = fs::path(scene_dir).lexically_normal();
  const std::string name = dir.filename().string();
  return name.empty() ? dir.parent_path().filename().string() : name;
}

}  // namespace

BopImageList ListSceneImages(const std::string& scene_dir) {
  BopImageList out;
  const std::string name = SceneFolderName(scene_dir);
  const auto id = ParseId(name);
  if (!id) {
    out.problems.push_back({name, "scene folder name '" + name + "' is not a scene id"});
    return out;
  }
  try {
    const json cams = ReadJson(fs::path(scene_dir) / "scene_camera.json");
    core::ThrowInputErrorUnless(
        cams.is_object(), "scene_camera.json in '" + scene_dir + "' is not an object of images");
    std::vector<int> ims;
    for (const auto& [key, value] : cams.items()) {
      const auto im = ParseId(key);
      if (im)
        ims.push_back(*im);
      else
        out.problems.push_back({Id6(*id), "scene_camera.json in '" + scene_dir + "' has a key '" +
                                              key + "' that is not an image id"});
    }
    std::sort(ims.begin(), ims.end());
    for (int im : ims) out.images.push_back({scene_dir, *id, im});
  } catch (const core::InputError& e) {
    out.problems.push_back({Id6(*id), e.what()});
  }
  return out;
}

BopImageList ListBopImages(const std::string& dataset_dir, const std::string& split,
                           const std::string& targets_file) {
  BopImageList out;
  std::map<int, std::vector<BopImage>> scenes;  // by scene id, images by id
  for (const std::string& dir : ListBopScenes(dataset_dir, split)) {
    BopImageList one = ListSceneImages(dir);
    for (auto& problem : one.problems) out.problems.push_back(std::move(problem));
    if (const auto id = ParseId(SceneFolderName(dir))) scenes[*id] = std::move(one.images);
  }
  if (targets_file.empty()) {
    for (auto& [id, images] : scenes)
      for (BopImage& image : images) out.images.push_back(std::move(image));
    return out;
  }
  const json targets = ReadJson(targets_file);
  core::ThrowInputErrorUnless(targets.is_array(), "the targets file '" + targets_file +
                                                      "' is not a list of {scene_id, im_id}");
  std::set<std::pair<int, int>> wanted;
  try {
    for (const auto& t : targets)
      wanted.insert({IntOf(t.at("scene_id")), IntOf(t.at("im_id"))});
  } catch (const json::exception& e) {
    throw core::InputError("malformed targets file '" + targets_file + "': " + e.what());
  }
  for (const auto& [scene, im] : wanted) {
    const std::string name = Id6(scene) + "_" + Id6(im);
    const auto it = scenes.find(scene);
    if (it == scenes.end()) {
      out.problems.push_back({name, "the targets name scene " + std::to_string(scene) +
                                        ", which is not in '" + dataset_dir + "/" + split + "'"});
      continue;
    }
    const auto found = std::find_if(it->second.begin(), it->second.end(),
                                    [im = im](const BopImage& b) { return b.im_id == im; });
    if (found == it->second.end())
      out.problems.push_back({name, "the targets name image " + std::to_string(im) +
                                        ", which scene_camera.json of scene " +
                                        std::to_string(scene) + " does not list"});
    else
      out.images.push_back(*found);
  }
  return out;
}

namespace {

/// The cell's configuration from scene_cell.json's contents (`file` names it in errors).
CellInfo CellInfoFrom(const json& c, const fs::path& file) {
  try {
    CellInfo cell;
    cell.board = BoardFromJson(c.at("board"), "the board in '" + file.string() + "'");
    const json& b = c.at("belt");
    cell.belt.width = b.at("width"), cell.belt.length = b.at("length");
    cell.belt.rail_height = b.at("rail_height"), cell.belt.rail_width = b.at("rail_width");
    cell.belt.floor_depth = b.at("floor_depth");
    if (c.contains("bin")) {
      const json& t = c.at("bin");
      cell.belt.bin = geometry::Bin{t.at("width"), t.at("depth"), t.at("height"), t.at("wall")};
      const geometry::Bin& bin = *cell.belt.bin;
      for (const double v : {bin.width, bin.depth, bin.height, bin.wall})
        core::ThrowInputErrorUnless(std::isfinite(v) && v > 0 && v < 10,
                                    "corrupt '" + file.string() +
                                        "': the bin's sizes must be positive metres");
    }
    return cell;
  } catch (const json::exception& e) {
    throw core::InputError("corrupt '" + file.string() + "': " + e.what());
  }
}

/// Whether scene_cell.json marks the world pose of scene_camera.json as the generator's truth.
bool WorldPoseIsTruth(const json& c) {
  const auto it = c.find("world_pose_is_truth");
  return it != c.end() && it->is_boolean() && it->get<bool>();
}

}  // namespace

std::optional<CellInfo> ReadCellInfo(const std::string& scene_dir) {
  const fs::path file = fs::path(scene_dir) / "scene_cell.json";
  if (!fs::exists(file)) return std::nullopt;
  return CellInfoFrom(ReadJson(file), file);
}

SceneView ReadBopScene(const std::string& dir, int im_id) {
  const fs::path root(dir);
  SceneView view;
  view.scene_dir = dir;
  view.im_id = im_id;
  const std::string folder = SceneFolderName(dir);
  const auto scene_id = ParseId(folder);
  core::ThrowInputErrorUnless(scene_id.has_value(),
                              "scene folder name '" + folder + "' is not a scene id (digits)");
  view.scene_id = *scene_id;
  const std::string key = std::to_string(im_id);
  const auto cams_file = ReadSceneJson(root / "scene_camera.json");
  const json& cams = *cams_file;
  if (!cams.is_object() || !cams.contains(key))
    throw core::InputError("scene_camera.json in '" + dir + "' has no image " + key);
  const json& cam = cams.at(key);
  try {
    const auto K = cam.at("cam_K");
    view.camera.fx = K.at(0).get<double>(), view.camera.cx = K.at(2).get<double>();
    view.camera.fy = K.at(4).get<double>(), view.camera.cy = K.at(5).get<double>();
    view.depth_scale = cam.value("depth_scale", 1.0);
    if (cam.contains("cam_dist"))
      view.camera.distortion = cam.at("cam_dist").get<std::array<double, 5>>();
    if (cam.contains("cam_R_w2c") && cam.contains("cam_t_w2c"))
      view.X_WK = PoseFromBop(cam.at("cam_R_w2c"), cam.at("cam_t_w2c")).inverse();
    core::ThrowInputErrorUnless(
        view.depth_scale > 0 && std::isfinite(view.depth_scale),
        "depth_scale of image " + key + " in '" + dir + "' is not positive");
  } catch (const json::exception& e) {
    throw core::InputError("corrupt camera entry in '" + (root / "scene_camera.json").string() +
                           "': " + e.what());
  }
  const std::string name = Id6(im_id) + ".png";
  if (!fs::exists(root / "depth" / name))
    throw core::InputError("missing or unreadable 16-bit depth image '" +
                           (root / "depth" / name).string() + "'");
  CheckImageSize((root / "depth" / name).string());  // before decoding: a header may lie
  const cv::Mat depth = cv::imread((root / "depth" / name).string(), cv::IMREAD_ANYDEPTH);
  if (depth.empty() || depth.type() != CV_16UC1)
    throw core::InputError("missing or unreadable 16-bit depth image '" +
                           (root / "depth" / name).string() + "'");
  view.camera.width = depth.cols, view.camera.height = depth.rows;
  const auto size = [&cam](const char* k) {
    return cam.contains(k) && cam.at(k).is_number_integer() ? cam.at(k).get<long>() : -1L;
  };
  if ((cam.contains("width") || cam.contains("height")) &&
      (size("width") != depth.cols || size("height") != depth.rows))
    throw core::InputError("depth image size does not match the intrinsics in '" + dir + "'");
  view.camera.Validate();
  view.depth = core::DepthImage(depth.cols, depth.rows);
  for (int y = 0; y < depth.rows; ++y)
    for (int x = 0; x < depth.cols; ++x)
      view.depth.at(x, y) = static_cast<float>(1e-3 * view.depth_scale * depth.at<uint16_t>(y, x));
  for (const std::string& image : {"gray/" + name, "rgb/" + name, "gray/" + Id6(im_id) + ".tif",
                                   "rgb/" + Id6(im_id) + ".jpg"}) {
    const fs::path p = root / image;  // public BOP datasets use png, jpg (rgb) or tif (ITODD gray)
    if (!fs::exists(p)) continue;
    CheckImageSize(p.string());
    const cv::Mat g = cv::imread(p.string(), cv::IMREAD_GRAYSCALE);
    if (g.empty()) throw core::InputError("unreadable image '" + p.string() + "'");
    view.gray = core::GrayImage(g.cols, g.rows);
    for (int y = 0; y < g.rows; ++y)
      std::copy(g.ptr<uint8_t>(y), g.ptr<uint8_t>(y) + g.cols, &view.gray.at(0, y));
    break;
  }
  // scene_cell.json, read once: the cell's configuration, and whether the world pose is the truth.
  if (const fs::path cell_file = root / "scene_cell.json"; fs::exists(cell_file)) {
    const json c = ReadJson(cell_file);
    view.cell = CellInfoFrom(c, cell_file);
    view.world_is_truth = view.X_WK.has_value() && WorldPoseIsTruth(c);
  }
  return view;
}

std::vector<std::string> ListBopScenes(const std::string& dir, const std::string& split) {
  const fs::path root = fs::path(dir) / split;
  std::vector<std::string> scenes;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(root, ec))
    if (e.is_directory() && fs::exists(e.path() / "scene_camera.json"))
      scenes.push_back(e.path().string());
  if (scenes.empty()) throw core::InputError("no scenes under '" + root.string() + "'");
  std::sort(scenes.begin(), scenes.end());
  return scenes;
}

std::map<int, std::string> ListBopModels(const std::string& dir) {
  std::map<int, std::string> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(fs::path(dir) / "models", ec)) {
    const std::string n = e.path().filename().string();
    if (n.rfind("obj_", 0) != 0 || e.path().extension() != ".ply") continue;
    if (const auto id = ParseId(e.path().stem().string().substr(4))) out[*id] = e.path().string();
  }
  return out;
}

std::map<int, geometry::ProductModel> ReadBopModels(const std::string& models_dir,
                                          std::vector<std::string>* skipped,
                                          std::vector<std::string>* warnings) {
  std::map<int, geometry::ProductModel> out;
  std::error_code ec;
  const json info = fs::exists(fs::path(models_dir) / "models_info.json")
                        ? ReadJson(fs::path(models_dir) / "models_info.json")
                        : json::object();
  for (const auto& e : fs::directory_iterator(models_dir, ec)) {
    const std::string n = e.path().filename().string();
    if (n.rfind("obj_", 0) != 0 || e.path().extension() != ".ply") continue;
    const auto parsed = ParseId(e.path().stem().string().substr(4));
    if (!parsed) {
      if (skipped == nullptr) throw core::InputError("model file '" + n + "' has no numeric id");
      skipped->push_back(n + ": no numeric id in the name");
      continue;
    }
    const int id = *parsed;
    geometry::ProductModel m;
    m.name = "obj_" + Id6(id);
    try {
      m.mesh = LoadMesh(e.path().string(), LengthUnit::kMillimetre);
    } catch (const core::InputError& error) {
      if (skipped == nullptr) throw;
      skipped->push_back(n + ": " + error.what());
      continue;
    }
    const std::string key = std::to_string(id);
    if (info.is_object() && info.contains(key)) {
      try {
        const json& i = info.at(key);
        m.name = i.value("name", m.name);
        if (i.contains("symmetries_continuous"))
          for (const auto& c : i["symmetries_continuous"]) {
            const auto axis = c.at("axis").get<std::vector<double>>();
            const auto offset = c.value("offset", std::vector<double>{0, 0, 0});
            const bool about_z = axis.size() == 3 && std::abs(axis[2]) > 0.999 &&
                                 offset.size() == 3 && std::abs(offset[0]) < 1e-6 &&
                                 std::abs(offset[1]) < 1e-6;
            if (about_z)
              m.symmetry.continuous_z = true;
            else if (warnings != nullptr)
              warnings->push_back(n +
                                  ": its continuous symmetry is not about the z axis through "
                                  "the origin; pose errors will ignore it");
          }
        if (i.contains("symmetries_discrete"))
          for (const auto& d : i["symmetries_discrete"]) {
            Eigen::Matrix4d T;
            for (int r = 0; r < 4; ++r)
              for (int c = 0; c < 4; ++c)
                T(r, c) = d.at(4 * r + c).get<double>() * (c == 3 && r < 3 ? 1e-3 : 1.0);
            m.symmetry.discrete.push_back(T);
          }
      } catch (const json::exception& e) {  // found by tests/fuzz/fuzz_bop_json
        throw core::InputError("malformed entry \"" + key + "\" in '" +
                               (fs::path(models_dir) / "models_info.json").string() +
                               "': " + e.what());
      }
    }
    out[id] = std::move(m);
  }
  if (out.empty()) throw core::InputError("no models (obj_NNNNNN.ply) in '" + models_dir + "'");
  return out;
}

}  // namespace stablegrasp::datasets
