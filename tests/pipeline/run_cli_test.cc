// `stablegrasp run` and `stablegrasp demo` as a user runs them: outputs, frames, determinism and
// the bad inputs of the issue (another camera's calibration, empty models, nothing on the belt,
// missing files, no accessible grasp).

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <numbers>
#include <nlohmann/json.hpp>

#include "datasets/bop.h"
#include "datasets/json_io.h"
#include "datasets/scene.h"
#include "tests/test_util.h"

namespace stablegrasp {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

json Json(const std::string& path) { return testing::ReadJson(path); }

core::Pose Pose(const json& j) { return datasets::PoseFromJson(j); }

Eigen::Vector3d Vec(const json& j) { return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()}; }

class RunCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir;
    ASSERT_EQ(testing::RunCli("generate --out " + dir_->File("ds") +
                              " --scenes 2 --seed 3 --objects 3")
                  .code,
              0);
  }
  static void TearDownTestSuite() { delete dir_; }
  static testing::TempDir* dir_;
};
testing::TempDir* RunCli::dir_ = nullptr;

TEST_F(RunCli, GraspsEveryProductInCellRobotAndObjectFramesAndIsDeterministic) {
  // A robot base 1 m along x, turned a quarter about z.
  core::Pose X_RC = core::Pose::Identity();
  X_RC.linear() = Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  X_RC.translation() = Eigen::Vector3d(1.0, 0, 0);
  const std::string cell = dir_->Write("cell.json", json({{"X_RC", datasets::PoseToJson(X_RC)}}).dump());
  const auto r = testing::RunCli("run --time-budget-ms 0 --dataset " + dir_->File("ds") + " --cell " + cell +
                                 " --out " + dir_->File("out"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("grasped"), std::string::npos) << r.out;
  int grasped = 0, robust = 0, held = 0;
  for (const char* scene : {"000000", "000001"}) {
    const json j = Json(dir_->File(std::string("out/scenes/") + scene + "_000000.json"));
    ASSERT_TRUE(j["ok"].get<bool>()) << j.dump();
    EXPECT_EQ(j["calibration"]["source"], "tags");
    for (const char* stage : {"calibrate", "segment", "register", "accessibility", "plan", "total"})
      EXPECT_TRUE(j["timings_ms"].contains(stage)) << stage;
    ASSERT_GE(j["objects"].size(), 3u);
    for (const json& o : j["objects"]) {
      if (!o.value("grasped", false)) continue;
      ++grasped;
      // Where its fingertips land on the true scene (the truth is read by evaluation only).
      ASSERT_TRUE(o.contains("at_truth")) << o.dump();
      const json& t = o["at_truth"];
      robust += t.value("robust", false) ? 1 : 0;
      held += t.value("holds_at_truth", false) ? 1 : 0;
      ASSERT_EQ(t["fingers"].size(), 3u);
      if (t.value("holds_at_truth", false)) {
        EXPECT_TRUE(t["accessible_at_truth"].get<bool>());
        EXPECT_GE(t["epsilon_at_truth"].get<double>(), 1e-4);
        EXPECT_GT(t["ssm_at_truth"].get<double>(), 0.0);
        for (const json& f : t["fingers"]) EXPECT_EQ(f["outcome"], "touched");
      }
      for (const char* key : {"X_CO", "ssm", "epsilon", "accessibility", "grasp", "contacts",
                              "timings_ms", "verification", "fitness"})
        EXPECT_TRUE(o.contains(key)) << key;
      const core::Pose X_CO = Pose(o["X_CO"]);
      const json& c = o["contacts"];
      ASSERT_EQ(c["C"].size(), 3u);
      for (size_t k = 0; k < 3; ++k) {
        const Eigen::Vector3d p_C = Vec(c["C"][k]["position"]);
        EXPECT_LT((X_RC * p_C - Vec(c["R"][k]["position"])).norm(), 1e-9);
        EXPECT_LT((X_CO * Vec(c["O"][k]["position"]) - p_C).norm(), 1e-9);
        // The fingertip comes in against the normal, or at most 60 degrees off it from above.
        const Eigen::Vector3d approach = Vec(c["C"][k]["approach"]);
        EXPECT_NEAR(approach.norm(), 1.0, 1e-9);
        EXPECT_LE(approach.dot(Vec(c["C"][k]["normal"])), -0.5 + 1e-9);
        EXPECT_GT(p_C.z(), 0.0);  // above the belt
      }
      const json& a = o["accessibility"];
      int sum = 0;
      for (auto& [cls, n] : a["counts"].items()) sum += n.get<int>();
      EXPECT_EQ(sum, a["nodes"].get<int>());
      EXPECT_GE(a["reachable"].get<int>(), 3);
      EXPECT_GT(o["ssm"].get<double>(), 0.0);
    }
  }
  EXPECT_GE(grasped, 4);
  EXPECT_GE(robust, 4);
  EXPECT_GE(held, robust);
  const json summary = Json(dir_->File("out/summary.json"));
  EXPECT_EQ(summary["at_truth"]["ground_truth_objects"], summary["ground_truth_objects"]);
  EXPECT_EQ(summary["holds_at_truth"], summary["at_truth"]["holds_at_truth"]);
  EXPECT_GE(summary["holds_at_truth"].get<int>(), 4);
  std::ifstream csv(dir_->File("out/poses_bop19.csv"));
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header, "scene_id,im_id,obj_id,score,R,t,time");
  EXPECT_TRUE(fs::exists(dir_->File("out/figures/000000_000000_overlay.png")));
  EXPECT_TRUE(fs::exists(dir_->File("out/figures/000000_000000_object0_top.png")));
  // The same seed gives the same grasps.
  ASSERT_NE(testing::RunCli("run --time-budget-ms 0 --scene " + dir_->File("ds/test/000000") + " --cell " + cell +
                            " --no-figures --out " + dir_->File("again"))
                .code,
            3);
  const json a = Json(dir_->File("out/scenes/000000_000000.json"));
  const json b = Json(dir_->File("again/scenes/000000_000000.json"));
  ASSERT_EQ(a["objects"].size(), b["objects"].size());
  for (size_t i = 0; i < a["objects"].size(); ++i)
    EXPECT_EQ(a["objects"][i].value("contacts", json()), b["objects"][i].value("contacts", json()));
}

TEST_F(RunCli, BadScenesAreReportedWhileTheOthersGoOn) {
  testing::TempDir d;
  fs::copy(dir_->File("ds"), d.File("ds"), fs::copy_options::recursive);
  // 000000: depth image missing; 000001: no tag image; 000002: nothing on the belt.
  fs::remove(d.File("ds/test/000000/depth/000000.png"));
  fs::remove_all(d.File("ds/test/000001/gray"));
  {
    const auto models = datasets::PrepareCatalogue("all");
    datasets::SceneParams sp;
    core::Rng rng(5);
    datasets::Scene scene = datasets::ComposeScene(models, sp, rng);
    scene.objects.clear();
    const auto frame = datasets::RenderScene(scene, models, datasets::DepthNoiseParams{}, rng);
    datasets::WriteBopScene(d.File("ds/test/000002"), scene, frame);
  }
  const auto r = testing::RunCli("run --time-budget-ms 0 --dataset " + d.File("ds") + " --out " + d.File("out"));
  EXPECT_EQ(r.code, 1) << r.out;
  const json s0 = Json(d.File("out/scenes/000000_000000.json"));
  EXPECT_FALSE(s0["ok"].get<bool>());
  EXPECT_FALSE(s0["error"].get<std::string>().empty());
  const json s1 = Json(d.File("out/scenes/000001_000000.json"));
  EXPECT_FALSE(s1["ok"].get<bool>());
  EXPECT_NE(s1["error"].get<std::string>().find("tag image"), std::string::npos) << s1.dump();
  const json s2 = Json(d.File("out/scenes/000002_000000.json"));
  EXPECT_TRUE(s2["ok"].get<bool>()) << s2.dump();
  EXPECT_EQ(s2["objects"].size(), 0u);
  EXPECT_EQ(Json(d.File("out/summary.json"))["scenes_failed"].get<int>(), 2);
}

// The evaluation at the truth must be able to fail: a calibration 15 mm off along the belt and
// across it moves every planned grasp 15 mm from its product (the rigid-motion metric it replaces
// stayed "robust" here), and the fingertips land elsewhere or on nothing.
TEST_F(RunCli, GraspsFromAShiftedCalibrationDoNotHoldAtTheTruth) {
  testing::TempDir d;
  const std::string scene = dir_->File("ds/test/000000");
  const auto good = testing::RunCli("run --time-budget-ms 0 --no-figures --scene " + scene +
                                    " --out " + d.File("good"));
  ASSERT_EQ(good.code, 0) << good.out;
  const json g = Json(d.File("good/scenes/000000_000000.json"));
  core::Pose X_CK = Pose(g["X_CK"]);
  X_CK.translation() += Eigen::Vector3d(0.015, 0.015, 0);
  const json cams = Json(scene + "/scene_camera.json");
  const std::string cal = d.Write(
      "shifted.json", json({{"X_CK", datasets::PoseToJson(X_CK)}, {"intrinsics", cams["0"]}}).dump());
  const auto bad = testing::RunCli("run --time-budget-ms 0 --no-figures --scene " + scene +
                                   " --calibration " + cal + " --out " + d.File("bad"));
  ASSERT_NE(bad.code, 3) << bad.out;
  const json sg = Json(d.File("good/summary.json")), sb = Json(d.File("bad/summary.json"));
  EXPECT_GE(sg["holds_at_truth"].get<int>(), 2) << sg.dump();
  EXPECT_LE(sb["holds_at_truth"].get<int>(), 1) << sb.dump();
  EXPECT_GE(sb["grasped"].get<int>(), 2) << sb.dump();  // planned and accepted, yet not holding
  // `evaluate` on the run folders reads the grasps back and finds the same.
  for (const char* out : {"good", "bad"}) {
    const auto e = testing::RunCli("evaluate --dataset " + dir_->File("ds") + " --results " +
                                   d.File(out));
    ASSERT_EQ(e.code, 0) << e.out;
    EXPECT_NE(e.out.find("at the truth"), std::string::npos) << e.out;
    const json ev = Json(d.File(std::string(out) + "/evaluation.json"))["grasps"];
    const json summary = Json(d.File(std::string(out) + "/summary.json"));
    EXPECT_EQ(ev["holds_at_truth"], summary["holds_at_truth"]) << out;
    EXPECT_EQ(ev["accessible_at_truth"], summary["accessible_at_truth"]) << out;
    EXPECT_EQ(ev["failures"].size(), 0u);
  }
}

TEST_F(RunCli, CalibrationOfAnotherCameraIsRefused) {
  testing::TempDir d;
  std::string error;
  const std::string other = testing::OtherCameraCalibration(d, &error);
  ASSERT_FALSE(other.empty()) << error;
  const auto r = testing::RunCli("run --time-budget-ms 0 --dataset " + dir_->File("ds") + " --calibration " + other +
                                 " --out " + d.File("out"));
  EXPECT_EQ(r.code, 1) << r.out;
  const json s0 = Json(d.File("out/scenes/000000_000000.json"));
  EXPECT_NE(s0["error"].get<std::string>().find("another camera"), std::string::npos) << s0.dump();
}

TEST_F(RunCli, EmptyModelsFolderAndUnreachableNodesAreClearErrors) {
  testing::TempDir d;
  fs::create_directories(d.File("empty"));
  const auto r = testing::RunCli("run --time-budget-ms 0 --dataset " + dir_->File("ds") + " --models " +
                                 d.File("empty") + " --out " + d.File("o"));
  EXPECT_EQ(r.code, 3) << r.out;
  EXPECT_NE(r.out.find("no models"), std::string::npos) << r.out;
  // A fingertip wider than any product: nothing is reachable, every object says why.
  const auto big = testing::RunCli("run --time-budget-ms 0 --scene " + dir_->File("ds/test/000000") +
                                   " --fingertip-radius 0.05 --no-figures --out " + d.File("big"));
  EXPECT_EQ(big.code, 1) << big.out;
  const json s = Json(d.File("big/scenes/000000_000000.json"));
  ASSERT_TRUE(s["ok"].get<bool>()) << s.dump();
  for (const json& o : s["objects"]) {
    EXPECT_FALSE(o.value("grasped", false));
    EXPECT_FALSE(o["grasp_reason"].get<std::string>().empty());
  }
}

TEST(DemoCli, RunsTheBuiltInDatasetAndPrintsTheTable) {
  testing::TempDir d;
  const auto r = testing::RunCli("demo --scenes 1 --out " + d.File("demo"));
  EXPECT_EQ(r.code, 0) << r.out;
  for (const char* column : {"model", "rot[deg]", "SSM[mm]", "epsilon", "accessible", "time[ms]"})
    EXPECT_NE(r.out.find(column), std::string::npos) << column;
  EXPECT_TRUE(fs::exists(d.File("demo/results/summary.json")));
  // Again into the same folder: the demo replaces its own outputs.
  EXPECT_EQ(testing::RunCli("demo --scenes 1 --out " + d.File("demo")).code, 0);
  // But never a folder it did not write.
  fs::create_directories(d.File("mine"));
  d.Write("mine/file.txt", "x");
  EXPECT_EQ(testing::RunCli("demo --scenes 1 --out " + d.File("mine")).code, 3);
}

}  // namespace
}  // namespace stablegrasp
