// libFuzzer target: the depth and grey PNG readers of a scene (the size check before decoding,
// OpenCV's decoder, our type and size checks). The first byte picks depth or grey.
#include <cstdint>

#include "core/error.h"
#include "datasets/bop.h"
#include "tests/fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace stablegrasp;
  if (size < 1) return 0;
  const auto scene = fuzz::Scratch() / "png_scene";
  static bool made = false;
  if (!made) {
    fuzz::WriteFile(scene / "scene_camera.json",
                    R"({"0": {"cam_K": [50, 0, 32, 0, 50, 24, 0, 0, 1], "depth_scale": 1.0}})");
    made = true;
  }
  // A valid 16-bit depth PNG stays for the grey case (64 x 48, made by the corpus's first file
  // when there is one; otherwise the grey case fails at the depth, which is fine too).
  const bool grey = data[0] % 2 == 1;
  fuzz::WriteFile(scene / (grey ? "gray" : "depth") / "000000.png", data + 1, size - 1);
  try {
    datasets::ReadBopScene(scene.string(), 0);
  } catch (const core::InputError&) {
  }
  return 0;
}
