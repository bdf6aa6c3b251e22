// libFuzzer target: the scene loader as a whole on a mutated scene folder. The input is a small
// archive of the scene's files (fuzz::UnpackScene).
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
  fuzz::UnpackScene(data, size, scene);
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
