// `stablegrasp localize` and `evaluate` on a small generated dataset, including broken scenes.

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "datasets/bop.h"
#include "datasets/mesh_io.h"
#include "tests/test_util.h"

namespace stablegrasp {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

using testing::ReadJson;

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
      testing::RunCli("localize --time-budget-ms 0 --dataset " + dir.File("ds") + " --out " + dir.File("out"));
  EXPECT_EQ(r.code, 1) << r.out;  // some scenes failed
  const auto s0 = ReadJson(dir.File("out/scenes/000000_000000.json"));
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
    const auto j = ReadJson(dir.File(std::string("out/scenes/") + scene + "_000000.json"));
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
  const auto e = ReadJson(dir.File("out/evaluation.json"));
  // Six true objects, four of them in the two broken scenes: scene 0's two are identified and
  // posed (MSSD < 0.1 d), no more.
  EXPECT_EQ(e["objects"].get<int>(), 6);
  EXPECT_EQ(e["identified"].get<int>(), 2);
  EXPECT_EQ(e["recalled_mssd_0.1d"].get<int>(), 2);
}

// The bad inputs in one dataset: an all-zero (all-invalid) depth image, a product whose
// model fails to load (its cluster is then from no known model), and a calibration made for
// another camera. Each is a clear per-scene or per-object error; the rest goes on.
TEST(LocalizeCli, AllZeroDepthBrokenModelAndOtherCamerasCalibration) {
  testing::TempDir dir;
  ASSERT_EQ(testing::RunCli("generate --out " + dir.File("ds") +
                            " --scenes 2 --seed 12 --objects 3")
                .code,
            0);
  // Scene 1: every depth pixel 0 (16-bit PNG, valid file, no returns).
  const cv::Mat zero(480, 640, CV_16UC1, cv::Scalar(0));
  ASSERT_TRUE(cv::imwrite(dir.File("ds/test/000001/depth/000000.png"), zero));
  // The model of scene 0's first product: corrupt.
  const auto gt = ReadJson(dir.File("ds/test/000000/scene_gt.json"));
  const int broken = gt["0"][0]["obj_id"].get<int>();
  char name[32];
  std::snprintf(name, sizeof(name), "ds/models/obj_%06d.ply", broken);
  dir.Write(std::string(name), "ply\nformat ascii 1.0\nelement vertex 3\nend_header\n1 2\n");
  const auto r =
      testing::RunCli("localize --time-budget-ms 0 --dataset " + dir.File("ds") + " --out " + dir.File("out"));
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("obj_"), std::string::npos) << "the broken model is named: " << r.out;
  const auto s0 = ReadJson(dir.File("out/scenes/000000_000000.json"));
  EXPECT_TRUE(s0["ok"].get<bool>()) << s0.dump();
  bool unknown = false;
  for (const auto& o : s0["objects"]) {
    if (o["found"].get<bool>()) {
      EXPECT_NE(o["obj_id"].get<int>(), broken) << "a model that did not load was reported";
    } else {
      unknown = true;
      EXPECT_FALSE(o["reason"].get<std::string>().empty());
    }
  }
  EXPECT_TRUE(unknown) << "the product of the broken model should be unknown: " << s0.dump();
  const auto s1 = ReadJson(dir.File("out/scenes/000001_000000.json"));
  EXPECT_FALSE(s1["ok"].get<bool>());
  EXPECT_NE(s1["error"].get<std::string>().find("no valid depth"), std::string::npos) << s1.dump();
  // Another camera's calibration: every scene refused, with the reason.
  std::string error;
  const std::string other = testing::OtherCameraCalibration(dir, &error);
  ASSERT_FALSE(other.empty()) << error;
  const auto m = testing::RunCli("localize --time-budget-ms 0 --dataset " + dir.File("ds") + " --calibration " +
                                 other + " --out " + dir.File("out_hd"));
  EXPECT_EQ(m.code, 1) << m.out;
  const auto h0 = ReadJson(dir.File("out_hd/scenes/000000_000000.json"));
  EXPECT_FALSE(h0["ok"].get<bool>());
  EXPECT_NE(h0["error"].get<std::string>().find("another camera"), std::string::npos) << h0.dump();
}

// `evaluate` pairs estimates with true objects one to one: two true copies of a product 6 mm
// apart and one estimate on the first count one identified object, not two (each nearest-match
// alone would take the same estimate twice).
TEST(LocalizeCli, EvaluateMatchesEstimatesOneToOne) {
  testing::TempDir dir;
  ASSERT_EQ(testing::RunCli("generate --out " + dir.File("ds") + " --scenes 1 --seed 2").code, 0);
  const std::string gt_file = dir.File("ds/test/000000/scene_gt.json");
  json gt = testing::ReadJson(gt_file);
  json first = gt["0"][0];
  json copy = first;
  copy["cam_t_m2c"][0] = first["cam_t_m2c"][0].get<double>() + 6.0;  // mm
  gt["0"] = json::array({first, copy});
  std::ofstream(gt_file) << gt.dump();
  fs::remove(dir.File("ds/test/000000/scene_cell.json"));  // its objects would be the old three
  fs::remove(dir.File("ds/test/000000/scene_gt_info.json"));
  json X_KO = json::array();
  for (int r = 0; r < 3; ++r)
    X_KO.push_back({first["cam_R_m2c"][3 * r], first["cam_R_m2c"][3 * r + 1],
                    first["cam_R_m2c"][3 * r + 2], first["cam_t_m2c"][r].get<double>() / 1e3});
  X_KO.push_back({0, 0, 0, 1});
  testing::TempDir out;
  out.Write("scenes/000000_000000.json",
            json({{"objects", {{{"found", true}, {"obj_id", first["obj_id"]}, {"X_KO", X_KO}}}}})
                .dump());
  const auto r = testing::RunCli("evaluate --dataset " + dir.File("ds") + " --results " + out.File(""));
  ASSERT_EQ(r.code, 0) << r.out;
  const json e = testing::ReadJson(out.File("evaluation.json"));
  EXPECT_EQ(e["objects"], 2);
  EXPECT_EQ(e["identified"], 1) << e.dump();
  EXPECT_EQ(e["recalled_mssd_0.1d"], 1);
}

TEST(LocalizeCli, EmptyModelsFolderIsAnInputError) {
  testing::TempDir dir;
  ASSERT_EQ(testing::RunCli("generate --out " + dir.File("ds") + " --scenes 1 --seed 2").code, 0);
  fs::create_directories(dir.File("empty"));
  const auto r = testing::RunCli("localize --time-budget-ms 0 --dataset " + dir.File("ds") + " --models " +
                                 dir.File("empty") + " --out " + dir.File("o"));
  EXPECT_EQ(r.code, 3) << r.out;
  EXPECT_NE(r.out.find("no models"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace stablegrasp

namespace stablegrasp {
namespace {

// A dataset as a public one comes (no scene_cell.json) localized in the support plane measured
// from the depth alone; a model written in metres is named in a warning; label images match the
// JSON's clusters.
TEST(LocalizeCli, WithoutACellFileInThePlanesFrameAndAModelInMetres) {
  testing::TempDir dir;
  ASSERT_EQ(testing::RunCli("generate --out " + dir.File("ds") +
                            " --scenes 2 --seed 11 --products closures --objects 2")
                .code,
            0);
  for (const char* s : {"000000", "000001"})
    fs::remove(dir.File(std::string("ds/test/") + s + "/scene_cell.json"));
  const auto r = testing::RunCli("localize --time-budget-ms 0 --dataset " + dir.File("ds") + " --out " +
                                 dir.File("out") + " --cell-frame plane");
  EXPECT_EQ(r.code, 0) << r.out;
  for (const char* s : {"000000", "000001"}) {
    const auto j = ReadJson(dir.File(std::string("out/scenes/") + s + "_000000.json"));
    ASSERT_TRUE(j["ok"].get<bool>()) << j.dump();
    EXPECT_EQ(j["cell_frame"]["source"], "plane");
    const cv::Mat labels = cv::imread(dir.File(std::string("out/labels/") + s + "_000000.png"),
                                      cv::IMREAD_ANYDEPTH);
    ASSERT_FALSE(labels.empty());
    double most = 0;
    cv::minMaxLoc(labels, nullptr, &most);
    int clusters = 0;
    for (const auto& o : j["objects"]) clusters = std::max(clusters, o["cluster"].get<int>() + 1);
    EXPECT_EQ(static_cast<int>(most), clusters);
  }
  const auto ev =
      testing::RunCli("evaluate --dataset " + dir.File("ds") + " --results " + dir.File("out"));
  ASSERT_EQ(ev.code, 0) << ev.out;
  const auto e = ReadJson(dir.File("out/evaluation.json"));
  EXPECT_EQ(e["objects"].get<int>(), 4);
  EXPECT_GE(e["recalled_mssd_0.1d"].get<int>(), 3) << e.dump();  // without any cell information
  // A model file in metres (as read, a thousandth of its size): a warning that names it.
  const auto models = datasets::ReadBopModels(dir.File("ds/models"));
  const int id = models.begin()->first;
  char name[64];
  std::snprintf(name, sizeof(name), "ds/models/obj_%06d.ply", id);
  datasets::SaveMesh(dir.File(name), models.begin()->second.mesh, datasets::LengthUnit::kMetre);
  const auto m = testing::RunCli("localize --time-budget-ms 0 --dataset " + dir.File("ds") + " --out " +
                                 dir.File("out_m") + " --cell-frame plane");
  EXPECT_NE(m.out.find("warning: model " + std::to_string(id)), std::string::npos) << m.out;
  EXPECT_NE(m.out.find("units"), std::string::npos) << m.out;
}

}  // namespace
}  // namespace stablegrasp
