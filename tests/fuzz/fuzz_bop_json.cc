// libFuzzer target: the BOP JSON readers on a scene folder: scene_camera.json (with a valid
// depth image), scene_gt.json, scene_gt_info.json, scene_cell.json (the cell's configuration),
// a models folder's models_info.json, and BOP's test targets. The first byte picks the file.
#include <cstdint>
#include <filesystem>

#include "core/error.h"
#include "datasets/bop.h"
#include "simulation/products.h"
#include "simulation/scene.h"
#include "tests/fuzz/fuzz_util.h"
#include "geometry/primitives.h"

namespace {

using namespace stablegrasp;

/// A valid one-image dataset to mutate one file of (made once per process).
const std::filesystem::path& Dataset() {
  static const std::filesystem::path root = [] {
    const auto r = fuzz::Scratch() / "ds";
    datasets::WriteBopModels(r.string(), {geometry::PrepareModel({"box", geometry::MakeBox({0.02, 0.03, 0.04}), {}})});
    datasets::Scene s;
    s.camera = core::CameraIntrinsics::Preset("640x480");
    s.camera.width = 64, s.camera.height = 48;
    datasets::SceneFrame frame;
    frame.depth = core::DepthImage(64, 48, 0.8f);
    frame.gray = core::GrayImage(64, 48, 90);
    frame.labels = core::LabelImage(64, 48, -1);
    datasets::WriteBopScene((r / "test" / "000000").string(), s, frame, 1.0);
    fuzz::WriteFile(r / "test" / "000000" / "scene_camera.json",
                    R"({"0": {"cam_K": [50, 0, 32, 0, 50, 24, 0, 0, 1], "depth_scale": 1.0}})");
    return r;
  }();
  return root;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const auto& root = Dataset();
  const auto scene = root / "test" / "000000";
  static const char* kFiles[] = {"scene_camera.json", "scene_gt.json", "scene_gt_info.json",
                                 "scene_cell.json", "../../models/models_info.json",
                                 "../../targets.json"};
  const int which = data[0] % 6;
  const auto file = scene / kFiles[which];
  // Keep the originals to put back.
  static std::string originals[6];
  static bool saved = false;
  if (!saved) {
    for (int i = 0; i < 6; ++i) {
      std::ifstream f(scene / kFiles[i], std::ios::binary);
      originals[i].assign(std::istreambuf_iterator<char>(f), {});
    }
    saved = true;
  }
  fuzz::WriteFile(file, data + 1, size - 1);
  try {
    switch (which) {
      case 0:
        datasets::ReadBopScene(scene.string(), 0);
        break;
      case 1:
      case 2:
      case 3:
        datasets::ReadBopGroundTruth(scene.string(), 0);
        datasets::ReadCellInfo(scene.string());
        break;
      case 4: {
        std::vector<std::string> skipped, warnings;
        datasets::ReadBopModels((root / "models").string(), &skipped, &warnings);
        break;
      }
      default:
        datasets::ListBopImages(root.string(), "test", (root / "targets.json").string());
    }
  } catch (const core::InputError&) {
  }
  fuzz::WriteFile(file, originals[which]);
  return 0;
}
