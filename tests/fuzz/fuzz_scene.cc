// libFuzzer target: the scene loader as a whole on a mutated scene folder. The input is a small
// archive: records of [file selector byte][length, 2 bytes little-endian][bytes]; the selector
// picks scene_camera.json, scene_gt.json, scene_cell.json, depth/000000.png or gray/000000.png.
// Then the images are listed, read and their truth read, as localize and run do.
#include <cstdint>
#include <filesystem>

#include "core/error.h"
#include "datasets/bop.h"
#include "tests/fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace stablegrasp;
  const auto scene = fuzz::Scratch() / "scene" / "000000";
  std::filesystem::remove_all(scene);
  std::filesystem::create_directories(scene);
  static const char* kFiles[] = {"scene_camera.json", "scene_gt.json", "scene_cell.json",
                                 "depth/000000.png", "gray/000000.png"};
  size_t at = 0;
  while (at + 3 <= size) {
    const int which = data[at] % 5;
    const size_t len = std::min<size_t>(size - at - 3, data[at + 1] | (data[at + 2] << 8));
    fuzz::WriteFile(scene / kFiles[which], data + at + 3, len);
    at += 3 + len;
  }
  try {
    const datasets::BopImageList list = datasets::ListSceneImages(scene.string());
    for (const datasets::BopImage& im : list.images) {
      try {
        datasets::ReadBopScene(im.scene_dir, im.im_id);
        datasets::ReadBopGroundTruth(im.scene_dir, im.im_id);
      } catch (const core::InputError&) {
      }
    }
  } catch (const core::InputError&) {
  }
  return 0;
}
