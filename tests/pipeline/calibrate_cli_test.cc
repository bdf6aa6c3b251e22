// `stablegrasp board` and `stablegrasp calibrate` as a user runs them, on a generated scene.

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "tests/test_util.h"

namespace stablegrasp {
namespace {

using testing::CliCode;

using testing::ReadJson;

TEST(CalibrateCli, GeneratedSceneGivesTheTrueCameraPose) {
  testing::TempDir dir;
  ASSERT_EQ(CliCode("generate --out " + dir.File("ds") + " --scenes 1 --seed 3 --camera 1280x720"), 0);
  const std::string scene = dir.File("ds/test/000000");
  dir.Write("cell.json", R"({"X_RC": [[1,0,0,0.5],[0,1,0,0],[0,0,1,-0.1],[0,0,0,1]]})");
  std::string out;
  ASSERT_EQ(CliCode("calibrate --image " + scene + "/gray/000000.png --board " + scene +
                    "/scene_cell.json --intrinsics " + scene + "/scene_camera.json --cell " +
                    dir.File("cell.json") + " --out " + dir.File("calibration.json"),
                &out),
            0)
      << out;
  const auto c = ReadJson(dir.File("calibration.json"));
  const auto truth = ReadJson(scene + "/scene_cell.json");
  double err2 = 0;
  for (int r = 0; r < 3; ++r)
    err2 += std::pow(c["X_CK"][r][3].get<double>() - truth["X_CK"][r][3].get<double>(), 2);
  EXPECT_LT(std::sqrt(err2), 0.5e-3);
  EXPECT_TRUE(c["reliable"].get<bool>());
  for (const char* key :
       {"X_CK", "intrinsics", "per_tag", "rms_px", "tags_used", "uncertainty", "X_RC", "X_RK"})
    EXPECT_TRUE(c.contains(key)) << key;
  EXPECT_NEAR(c["X_RK"][0][3].get<double>(), 0.5 + c["X_CK"][0][3].get<double>(), 1e-9);
}

TEST(CalibrateCli, BadInputsAreClear) {
  testing::TempDir dir;
  ASSERT_EQ(CliCode("board --out " + dir.File("b.png") + " --json " + dir.File("b.json") + " --pdf " +
                dir.File("b.pdf") + " --rows 1 --cols 3 --dpi 100"),
            0);
  EXPECT_TRUE(std::filesystem::file_size(dir.File("b.pdf")) > 100);
  dir.Write("cam.json",
            R"({"fx": 570, "fy": 570, "cx": 319.5, "cy": 239.5, "width": 640, "height": 480})");
  dir.Write("corrupt.png", "\x89PNG\r\n garbage");
  std::string out;
  EXPECT_EQ(CliCode("calibrate --image " + dir.File("corrupt.png") + " --board " + dir.File("b.json") +
                    " --intrinsics " + dir.File("cam.json") + " --out " + dir.File("c.json"),
                &out),
            3)
      << out;
  // The board print itself, seen by a 640x480 camera? Its size differs from the intrinsics:
  // refused.
  EXPECT_EQ(CliCode("calibrate --image " + dir.File("b.png") + " --board " + dir.File("b.json") +
                    " --intrinsics " + dir.File("cam.json") + " --out " + dir.File("c.json"),
                &out),
            3)
      << out;
  EXPECT_NE(out.find("intrinsics"), std::string::npos) << out;
  auto board = ReadJson(dir.File("b.json"));
  board["tags"][1]["id"] = board["tags"][0]["id"];
  std::ofstream(dir.File("dup.json")) << board.dump();
  EXPECT_EQ(CliCode("calibrate --image " + dir.File("b.png") + " --board " + dir.File("dup.json") +
                    " --intrinsics " + dir.File("cam.json") + " --out " + dir.File("c.json"),
                &out),
            3);
  EXPECT_NE(out.find("twice"), std::string::npos) << out;
  board = ReadJson(dir.File("b.json"));
  board["tag_size"] = -1;
  std::ofstream(dir.File("neg.json")) << board.dump();
  EXPECT_EQ(CliCode("calibrate --image " + dir.File("b.png") + " --board " + dir.File("neg.json") +
                " --intrinsics " + dir.File("cam.json") + " --out " + dir.File("c.json")),
            3);
  // A grey image with no tags: a result with the reason, exit code 1.
  ASSERT_EQ(CliCode("generate --out " + dir.File("ds") + " --scenes 1 --seed 2"), 0);
  EXPECT_EQ(CliCode("calibrate --image " + dir.File("ds/test/000000/mask_visib/000000_000000.png") +
                    " --board " + dir.File("b.json") + " --intrinsics " + dir.File("cam.json") +
                    " --out " + dir.File("c.json"),
                &out),
            1)
      << out;
  EXPECT_EQ(ReadJson(dir.File("c.json"))["reason"], "no tag in view");
}

}  // namespace
}  // namespace stablegrasp
