// Bounded resources (issue #15 item 4): a mesh or image larger than the limits, a PNG whose
// header lies, a JSON nested 100,000 deep and a models_info with NaN or infinite diameters give
// clear errors (or are read as configuration they do not affect), never a crash or a swap.
// (A NaN cannot be written in JSON: a diameter of "NaN", null or -1 is ignored, as diameters are
// computed from the meshes; 1e999 makes the file corrupt.)

#include "datasets/limits.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "datasets/bop.h"
#include "datasets/json_io.h"
#include "datasets/mesh_io.h"
#include "simulation/products.h"
#include "simulation/scene.h"
#include "tests/test_util.h"
#include "geometry/primitives.h"

namespace stablegrasp::datasets {
// Tests of the readers beside the geometry and the simulator that make their inputs.
using namespace stablegrasp::geometry;    // NOLINT
using namespace stablegrasp::simulation;  // NOLINT

namespace {

/// Restores the default limits when a test ends.
struct Limits {
  explicit Limits(const ReadLimits& l) { SetReadLimits(l); }
  ~Limits() { SetReadLimits(ReadLimits{}); }
};

std::string PngHeader(uint32_t width, uint32_t height) {
  std::string h = "\x89PNG\r\n\x1a\n";
  h += std::string("\0\0\0\x0d", 4) + "IHDR";
  for (const uint32_t v : {width, height})
    for (int s = 24; s >= 0; s -= 8) h += static_cast<char>((v >> s) & 0xff);
  h += std::string("\x10\0\0\0", 4);  // 16-bit grey, then nothing: the data is missing
  return h;
}

/// A one-image public-layout scene whose depth PNG is `depth_png` (bytes).
std::string SceneWithDepth(const testing::TempDir& dir, const std::string& depth_png) {
  const std::string scene = dir.File("ds/test/000000");
  dir.Write("ds/test/000000/scene_camera.json",
            R"({"0": {"cam_K": [572.4, 0, 325.3, 0, 573.6, 242.0, 0, 0, 1], "depth_scale": 1.0}})");
  std::filesystem::create_directories(scene + "/depth");
  std::ofstream(scene + "/depth/000000.png", std::ios::binary) << depth_png;
  return scene;
}

TEST(Limits, APngHeaderIsReadBeforeDecoding) {
  testing::TempDir dir;
  const std::string png = dir.Write("a.png", PngHeader(16000, 16000));
  const auto size = PngSize(png);
  ASSERT_TRUE(size.has_value());
  EXPECT_EQ(size->first, 16000);
  EXPECT_EQ(size->second, 16000);
  EXPECT_FALSE(PngSize(dir.Write("b.png", "not a png at all, long enough to have a header")));
  EXPECT_FALSE(PngSize(dir.Write("c.png", "\x89PNG")));
}

TEST(Limits, A16000By16000DepthImageIsRefusedByItsHeader) {
  testing::TempDir dir;
  const std::string scene = SceneWithDepth(dir, PngHeader(16000, 16000));
  testing::ExpectThrowContaining<core::InputError>([&] { ReadBopScene(scene, 0); }, "16000x16000");
  testing::ExpectThrowContaining<core::InputError>([&] { ReadBopScene(scene, 0); },
                                                   "--max-image-pixels");
}

TEST(Limits, APngWhoseHeaderLiesAboutItsSizeIsUnreadableNotACrash) {
  testing::TempDir dir;
  // 640 x 480 claimed, no image data; then one claiming a zero width.
  // (The last: both sides near 2^32, whose product overflowed a signed 64-bit integer.)
  for (const auto& header : {PngHeader(640, 480), PngHeader(0, 480), PngHeader(1u << 31, 2),
                             PngHeader(0xffffffffu, 0xffffffffu)}) {
    const std::string scene = SceneWithDepth(dir, header);
    EXPECT_THROW(ReadBopScene(scene, 0), core::InputError);
  }
  // A real 640 x 480 depth image passes.
  Scene s;
  s.camera = core::CameraIntrinsics::Preset("640x480");
  SceneFrame frame;
  frame.depth = core::DepthImage(640, 480, 0.8f);
  frame.gray = core::GrayImage(640, 480, 90);
  frame.labels = core::LabelImage(640, 480, -1);
  WriteBopScene(dir.File("ours"), s, frame, 1.0);
  const std::string bytes = testing::ReadBytes(dir.File("ours/depth/000000.png"));
  EXPECT_NO_THROW(ReadBopScene(SceneWithDepth(dir, bytes), 0));
  // ... and is refused under a lower limit.
  ReadLimits low;
  low.max_image_pixels = 640 * 480 - 1;
  const Limits scoped(low);
  EXPECT_THROW(ReadBopScene(SceneWithDepth(dir, bytes), 0), core::InputError);
}

TEST(Limits, AMeshOverTheTriangleLimitIsRefused) {
  testing::TempDir dir;
  const core::TriangleMesh box = MakeBox({0.02, 0.03, 0.04});  // 12 triangles
  const std::string stl = dir.File("box.stl"), ply = dir.File("box.ply");
  SaveMesh(stl, box);
  SaveMesh(ply, box);
  EXPECT_NO_THROW(LoadMesh(stl));
  ReadLimits low;
  low.max_triangles = 11;
  const Limits scoped(low);
  for (const std::string& path : {stl, ply}) {  // by the STL header, and after import
    try {
      LoadMesh(path);
      ADD_FAILURE() << path;
    } catch (const core::InputError& e) {
      if (path == stl) {  // by its header's count
        EXPECT_NE(std::string(e.what()).find("12 triangles"), std::string::npos) << e.what();
      }
      EXPECT_NE(std::string(e.what()).find("--max-triangles"), std::string::npos) << e.what();
    }
  }
  // A binary STL whose header claims 10 million triangles but holds 12: Assimp's error, not a
  // 500 MB allocation by ours.
  std::string bytes = testing::ReadBytes(stl);
  const uint32_t claimed = 10'000'000;
  std::memcpy(bytes.data() + 80, &claimed, 4);
  const std::string liar = dir.Write("liar.stl", bytes);
  EXPECT_THROW(LoadMesh(liar), core::InputError);
}

TEST(Limits, AJsonNested100000DeepIsAnInputError) {
  testing::TempDir dir;
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  const std::string scene = dir.File("s");
  dir.Write("s/scene_gt.json", deep);
  EXPECT_THROW(ReadBopGroundTruth(scene, 0), core::InputError);
  dir.Write("s/scene_camera.json", "{\"0\": " + deep + "}");
  EXPECT_THROW(ReadBopScene(scene, 0), core::InputError);
  const std::string open_only = std::string(100000, '{');
  EXPECT_THROW(ReadJsonFile(dir.Write("open.json", open_only)), core::InputError);
}

TEST(Limits, NanAndInfiniteDiametersInModelsInfoAreNotUsed) {
  testing::TempDir dir;
  WriteBopModels(dir.File("ds"), {PrepareModel({"box", MakeBox({0.02, 0.03, 0.04}), {}})});
  for (const char* info : {R"({"1": {"diameter": "NaN"}})", R"({"1": {"diameter": -1}})",
                           R"({"1": {"diameter": null, "name": "box"}})"}) {
    dir.Write("ds/models/models_info.json", info);
    std::vector<std::string> skipped, warnings;
    const auto models = ReadBopModels(dir.File("ds/models"), &skipped, &warnings);
    EXPECT_EQ(models.size(), 1u) << info;  // diameters are computed from the mesh
  }
  // A number JSON cannot hold: the file is named as corrupt.
  dir.Write("ds/models/models_info.json", R"({"1": {"diameter": 1e999}})");
  testing::ExpectThrowContaining<core::InputError>([&] { ReadBopModels(dir.File("ds/models")); },
                                                   "models_info.json");
}

}  // namespace
}  // namespace stablegrasp::datasets
