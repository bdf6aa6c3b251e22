// `stablegrasp generate` as a user runs it.

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "datasets/mesh_io.h"
#include "simulation/products.h"
#include "tests/test_util.h"
#include "geometry/primitives.h"

namespace stablegrasp {
namespace {

namespace fs = std::filesystem;

using testing::CliCode;

std::string Contents(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

TEST(Generate, SameArgumentsGiveByteIdenticalDatasets) {
  testing::TempDir dir;
  const std::string args = " --scenes 2 --seed 4 --objects 2-4 --clutter 0.5";
  ASSERT_EQ(CliCode("generate --out " + dir.File("a") + args), 0);
  ASSERT_EQ(CliCode("generate --out " + dir.File("b") + args), 0);
  int files = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir.File("a"))) {
    if (!e.is_regular_file()) continue;
    const fs::path other = dir.File("b") / fs::relative(e.path(), dir.File("a"));
    ASSERT_TRUE(fs::exists(other)) << other;
    EXPECT_EQ(Contents(e.path()), Contents(other)) << e.path();
    ++files;
  }
  EXPECT_GT(files, 20);
  for (const char* f : {"models/models_info.json", "test/000000/scene_camera.json",
                        "test/000000/scene_gt.json", "test/000000/scene_gt_info.json",
                        "test/000000/scene_cell.json", "test/000000/depth/000000.png",
                        "test/000000/gray/000000.png", "test/000001/mask_visib/000000_000000.png"})
    EXPECT_TRUE(fs::exists(dir.File("a") + "/" + f)) << f;
  ASSERT_EQ(CliCode("generate --out " + dir.File("c") + " --scenes 2 --seed 5 --objects 2-4"), 0);
  EXPECT_NE(Contents(dir.File("a") + "/test/000000/depth/000000.png"),
            Contents(dir.File("c") + "/test/000000/depth/000000.png"));
}

TEST(Generate, BadRequestsFailWithOneLineAndLeaveNoDataset) {
  testing::TempDir dir;
  datasets::SaveMesh(dir.File("huge.stl"), geometry::MakeBox({0.3, 0.3, 0.05}),
                     datasets::LengthUnit::kMetre);
  datasets::SaveMesh(dir.File("big.stl"), geometry::MakeBox({0.1, 0.1, 0.03}),
                     datasets::LengthUnit::kMetre);
  dir.Write("broken.stl", "solid x\n facet normal 0 0 1\n outer loop\n vertex 0 0");
  const std::string cases[] = {
      "--products teapots",
      "--products " + dir.File("broken.stl"),
      "--products " + dir.File("huge.stl") + " --unit m",
      "--objects 12 --products " + dir.File("big.stl") + " --unit m",  // about 6 fit
      "--camera-height 0.25 --camera-height-max 0.25",
      "--objects 3-x",
      "--pile 3 --bin 0.3,x,0.1",
      "--pile 4 --bin 0.3,0.5,0.1",    // wider than the belt between the tag rows
      "--pile 40 --bin 0.07,0.07,0.03",  // cannot hold them
  };
  for (const auto& c : cases) {
    std::string out;
    EXPECT_EQ(CliCode("generate --out " + dir.File("ds") + " --scenes 2 " + c, &out), 3)
        << c << ": " << out;
    EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << out;
    EXPECT_EQ(out.rfind("error: ", 0), 0u) << out;
    EXPECT_FALSE(fs::exists(dir.File("ds"))) << c;
    EXPECT_FALSE(fs::exists(dir.File("ds.partial"))) << c;
  }
  fs::create_directories(dir.File("full"));
  dir.Write("full/keep.txt", "x");
  EXPECT_EQ(CliCode("generate --out " + dir.File("full") + " --scenes 1"), 3);
  EXPECT_TRUE(fs::exists(dir.File("full/keep.txt")));
}

TEST(Generate, APileIsDroppedIntoABinWithItsWallsInTheCellAndObjectsHidingEachOther) {
  testing::TempDir dir;
  ASSERT_EQ(CliCode("generate --out " + dir.File("p") + " --scenes 1 --seed 3 --pile 8"), 0);
  const nlohmann::json cell =
      nlohmann::json::parse(Contents(dir.File("p") + "/test/000000/scene_cell.json"));
  ASSERT_TRUE(cell.contains("bin"));
  EXPECT_GT(cell.at("bin").at("height").get<double>(), 0);
  EXPECT_EQ(cell.at("objects").size(), 8u);
  EXPECT_EQ(cell.at("objects").at(0).at("resting_pose"), -1);
  const nlohmann::json info =
      nlohmann::json::parse(Contents(dir.File("p") + "/test/000000/scene_gt_info.json"));
  int hidden = 0;
  for (const auto& o : info.at("0")) hidden += o.at("visib_fract").get<double>() < 0.9 ? 1 : 0;
  EXPECT_GE(hidden, 1) << "a pile of 8 where nothing hides anything";
  const nlohmann::json dataset =
      nlohmann::json::parse(Contents(dir.File("p") + "/dataset_info.json"));
  EXPECT_EQ(dataset.at("pile"), 8);
  std::string out;
  EXPECT_NE(CliCode("generate --out " + dir.File("q") + " --scenes 1 --bin 0.2,0.2,0.1", &out), 0)
      << "--bin without --pile: " << out;
}

}  // namespace
}  // namespace stablegrasp
