// `stablegrasp localize` and `evaluate` on a small generated dataset, including broken scenes.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "tests/test_util.h"

namespace stablegrasp {
namespace {

namespace fs = std::filesystem;

nlohmann::json Json(const std::string& path) { return testing::ReadJson(path); }

TEST(LocalizeCli, PosesProductsWritesBopCsvAndSurvivesBrokenScenes) {
  testing::TempDir dir;
  ASSERT_EQ(testing::RunCli("generate --out " + dir.File("ds") +
                            " --scenes 3 --seed 11 --products closures --objects 2")
                .code,
            0);
  // Break scene 1: an all-zero depth image; scene 2: its depth image removed.
  fs::copy_file(dir.File("ds/test/000000/mask_visib/000000_000000.png"),
                dir.File("ds/test/000001/depth/000000.png"),
                fs::copy_options::overwrite_existing);  // 8-bit: unreadable as 16-bit depth
  fs::remove(dir.File("ds/test/000002/depth/000000.png"));
  const auto r =
      testing::RunCli("localize --dataset " + dir.File("ds") + " --out " + dir.File("out"));
  EXPECT_EQ(r.code, 1) << r.out;  // some scenes failed
  const auto s0 = Json(dir.File("out/scenes/000000.json"));
  EXPECT_TRUE(s0["ok"].get<bool>()) << s0.dump();
  // Every cluster is reported with its scores, found or not (quality is measured by
  // registration_test and the README numbers, not here).
  ASSERT_GE(s0["objects"].size(), 1u);
  for (const auto& o : s0["objects"]) {
    for (const char* key : {"found", "fitness", "verification", "score", "time_ms"})
      EXPECT_TRUE(o.contains(key)) << key;
    if (!o["found"].get<bool>()) {
      EXPECT_FALSE(o["reason"].get<std::string>().empty());
    }
  }
  for (const char* key : {"timings_ms", "belt", "objects", "cell_frame"})
    EXPECT_TRUE(s0.contains(key)) << key;
  for (const char* scene : {"000001", "000002"}) {
    const auto j = Json(dir.File(std::string("out/scenes/") + scene + ".json"));
    EXPECT_FALSE(j["ok"].get<bool>());
    EXPECT_FALSE(j["error"].get<std::string>().empty());
  }
  std::ifstream csv(dir.File("out/poses_bop19.csv"));
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header, "scene_id,im_id,obj_id,score,R,t,time");
  const auto ev =
      testing::RunCli("evaluate --dataset " + dir.File("ds") + " --results " + dir.File("out"));
  EXPECT_EQ(ev.code, 0) << ev.out;
  const auto e = Json(dir.File("out/evaluation.json"));
  EXPECT_EQ(e["objects"].get<int>(), 6);
  EXPECT_LE(e["identified"].get<int>(), 6);
}

TEST(LocalizeCli, EmptyModelsFolderIsAnInputError) {
  testing::TempDir dir;
  ASSERT_EQ(testing::RunCli("generate --out " + dir.File("ds") + " --scenes 1 --seed 2").code, 0);
  fs::create_directories(dir.File("empty"));
  const auto r = testing::RunCli("localize --dataset " + dir.File("ds") + " --models " +
                                 dir.File("empty") + " --out " + dir.File("o"));
  EXPECT_EQ(r.code, 3) << r.out;
  EXPECT_NE(r.out.find("no models"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace stablegrasp
