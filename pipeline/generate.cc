#include "pipeline/generate.h"

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "datasets/bop.h"
#include "datasets/json_io.h"
#include "geometry/mass_properties.h"
#include "geometry/mesh_topology.h"
#include "simulation/products.h"

namespace stablegrasp::pipeline {
namespace {

namespace fs = std::filesystem;

/// Independent, well-mixed seed per scene (splitmix64), so scene k does not depend on the count.
uint64_t SceneSeed(uint64_t seed, uint64_t scene) {
  uint64_t z = seed * 0x9E3779B97F4A7C15ull + scene + 1;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

}  // namespace

std::vector<geometry::PreparedModel> LoadProductModels(const std::vector<std::string>& products,
                                                       datasets::LengthUnit unit) {
  std::vector<geometry::PreparedModel> models;
  core::ThrowInputErrorUnless(!products.empty(), "no products given");
  for (const auto& p : products) {
    if (p == "closures" || p == "random" || p == "all") {
      for (auto& m : simulation::PrepareCatalogue(p)) models.push_back(std::move(m));
      continue;
    }
    if (!fs::exists(p))
      throw core::InputError("unknown product '" + p +
                             "': use closures, random, all, or an existing CAD file");
    geometry::ProductModel m;
    m.name = fs::path(p).stem().string();
    m.mesh = geometry::OrientOutward(datasets::LoadMesh(p, unit));
    const geometry::MeshTopology t = geometry::CheckTopology(m.mesh);
    core::ThrowInputErrorUnless(t.closed(),
                                "CAD file '" + p + "' is not a closed mesh (" + t.Describe() + ")");
    models.push_back(geometry::PrepareModel(std::move(m)));
  }
  return models;
}

GenerateResult GenerateDataset(const GenerateParams& p,
                               const std::function<void(int, int)>& progress) {
  const auto start = std::chrono::steady_clock::now();
  core::ThrowInputErrorUnless(!p.out_dir.empty(), "--out is required");
  core::ThrowInputErrorUnless(p.scenes >= 1 && p.scenes <= 100000, "--scenes must be in 1..100000");
  const fs::path out = fs::absolute(p.out_dir);
  std::error_code ec;
  if (fs::exists(out) && !fs::is_empty(out, ec))
    throw core::InputError("'" + p.out_dir +
                           "' exists and is not empty: remove it or choose another --out");
  const std::vector<geometry::PreparedModel> models = LoadProductModels(p.products, p.unit);
  // Validate the scene parameters before writing anything.
  {
    core::Rng probe(SceneSeed(p.seed, 0));
    simulation::ComposeScene(models, p.scene, probe);
  }

  const fs::path tmp = out.parent_path() / (out.filename().string() + ".partial");
  fs::remove_all(tmp, ec);
  fs::create_directories(tmp);
  try {
    datasets::WriteBopModels(tmp.string(), models);
    const core::CameraIntrinsics k = core::CameraIntrinsics::Preset(p.scene.camera);
    nlohmann::json camera = {{"cx", k.cx},        {"cy", k.cy},       {"fx", k.fx},
                             {"fy", k.fy},        {"width", k.width}, {"height", k.height},
                             {"depth_scale", 0.1}};
    datasets::WriteJsonFile((tmp / "camera.json").string(), camera);  // checked: a full disk throws
    nlohmann::json info = {{"generator", "stablegrasp generate"},
                           {"seed", p.seed},
                           {"scenes", p.scenes},
                           {"products", p.products},
                           {"objects", {p.scene.min_objects, p.scene.max_objects}},
                           {"clutter", p.scene.clutter},
                           {"noise", p.noise.enabled ? "kinect" : "none"},
                           {"camera", p.scene.camera},
                           {"split", p.split}};
    if (p.scene.pile > 0) {
      const geometry::Bin& b = p.scene.pile_physics.bin;
      info["pile"] = p.scene.pile;
      info["bin"] = {{"width", b.width}, {"depth", b.depth}, {"height", b.height}, {"wall", b.wall}};
      info.erase("objects");
      info.erase("clutter");
    }
    if (p.world_pose) info["world_pose"] = "oracle: the true camera pose as cam_R_w2c/cam_t_w2c";
    datasets::WriteJsonFile((tmp / "dataset_info.json").string(), info);
    for (int s = 0; s < p.scenes; ++s) {
      core::Rng rng(SceneSeed(p.seed, static_cast<uint64_t>(s)));
      const datasets::Scene scene = simulation::ComposeScene(models, p.scene, rng);
      const datasets::SceneFrame frame = simulation::RenderScene(
          scene, models, p.noise, rng, p.scene.gray_blur_px, p.scene.gray_noise);
      char name[16];
      std::snprintf(name, sizeof(name), "%06d", s);
      datasets::WriteBopScene((tmp / p.split / name).string(), scene, frame, 0.1, p.world_pose);
      if (progress) progress(s + 1, p.scenes);
    }
    fs::remove_all(out, ec);  // empty by the check above
    fs::rename(tmp, out);
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
  GenerateResult r;
  r.scenes = p.scenes;
  r.models = static_cast<int>(models.size());
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

}  // namespace stablegrasp::pipeline
