// The regression gates of `stablegrasp evaluate` on a seeded set generated at test time
// (tests/regression/README.md): the pipeline must stay within tests/regression/thresholds.json,
// and the gates must catch a run that does not (a wrong calibration), by the thresholds and
// against a baseline; bad thresholds files and another dataset's results are input errors.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "datasets/json_io.h"
#include "tests/test_util.h"

namespace stablegrasp {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::string kThresholds = STABLEGRASP_SOURCE_DIR "/tests/regression/thresholds.json";

class Regression : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir;
    ASSERT_EQ(testing::RunCli("generate --out " + dir_->File("ds") +
                              " --scenes 10 --seed 77 --objects 3-5 --clutter 0.5")
                  .code,
              0);
    const auto r = testing::RunCli("run --time-budget-ms 0 --no-figures --dataset " +
                                   dir_->File("ds") + " --out " + dir_->File("good"));
    ASSERT_LE(r.code, 1) << r.out;
  }
  static void TearDownTestSuite() { delete dir_; }
  static testing::TempDir* dir_;
};
testing::TempDir* Regression::dir_ = nullptr;

TEST_F(Regression, TheSeededSetStaysWithinTheCheckedInThresholds) {
  const auto e = testing::RunCli("evaluate --dataset " + dir_->File("ds") + " --results " +
                                 dir_->File("good") + " --thresholds " + kThresholds);
  EXPECT_EQ(e.code, 0) << e.out;
  const json ev = testing::ReadJson(dir_->File("good/evaluation.json"));
  ASSERT_TRUE(ev.contains("gates")) << ev.dump();
  EXPECT_TRUE(ev["gates"]["passed"].get<bool>()) << ev["gates"].dump(1);
  EXPECT_EQ(ev["gates"]["gates"].size(), testing::ReadJson(kThresholds).size());
  // The metrics evaluate reports beside the gates.
  for (const char* m : {"pose.recall", "grasps.holds_share", "grasps.ssm_mm.p50",
                        "grasps.epsilon.p90", "latency.total.p90", "latency.plan.p50",
                        "segmentation.mean_iou"})
    EXPECT_TRUE(ev["metrics"].contains(m)) << m;
  // Against itself as the baseline: nothing regressed.
  fs::copy_file(dir_->File("good/evaluation.json"), dir_->File("baseline.json"),
                fs::copy_options::overwrite_existing);
  const auto b = testing::RunCli("evaluate --dataset " + dir_->File("ds") + " --results " +
                                 dir_->File("good") + " --baseline " + dir_->File("baseline.json"));
  EXPECT_EQ(b.code, 0) << b.out;
}

// Every scene's camera taken to be where the first scene's is: poses and grasps are lost, and
// the gates say which.
TEST_F(Regression, AWrongCalibrationCrossesTheGates) {
  const json first = testing::ReadJson(dir_->File("good/scenes/000000_000000.json"));
  const json cams = testing::ReadJson(dir_->File("ds/test/000000/scene_camera.json"));
  const std::string cal = dir_->Write(
      "fixed.json", json({{"X_CK", first["X_CK"]}, {"intrinsics", cams["0"]}}).dump());
  const auto r = testing::RunCli("run --time-budget-ms 0 --no-figures --dataset " +
                                 dir_->File("ds") + " --calibration " + cal + " --out " +
                                 dir_->File("bad"));
  ASSERT_LE(r.code, 1) << r.out;
  const auto e = testing::RunCli("evaluate --dataset " + dir_->File("ds") + " --results " +
                                 dir_->File("bad") + " --thresholds " + kThresholds);
  EXPECT_EQ(e.code, 1) << e.out;
  EXPECT_NE(e.out.find("FAILED pose.recall"), std::string::npos) << e.out;
  EXPECT_NE(e.out.find("FAILED grasps.holds_share"), std::string::npos) << e.out;
  // And against the good run as the baseline.
  const auto good = testing::RunCli("evaluate --dataset " + dir_->File("ds") + " --results " +
                                    dir_->File("good"));
  ASSERT_EQ(good.code, 0) << good.out;
  fs::copy_file(dir_->File("good/evaluation.json"), dir_->File("good_baseline.json"),
                fs::copy_options::overwrite_existing);
  const auto b = testing::RunCli("evaluate --dataset " + dir_->File("ds") + " --results " +
                                 dir_->File("bad") + " --baseline " +
                                 dir_->File("good_baseline.json"));
  EXPECT_EQ(b.code, 1) << b.out;
  EXPECT_NE(b.out.find("FAILED pose.recall vs baseline"), std::string::npos) << b.out;
}

TEST_F(Regression, BadThresholdsBaselinesAndAnotherDatasetsResultsAreInputErrors) {
  const std::string base =
      "evaluate --dataset " + dir_->File("ds") + " --results " + dir_->File("good");
  const std::pair<const char*, const char*> bad[] = {
      {R"({"pose.recal": {"min": 0.9}})", "pose.recal"},
      {R"({"pose.recall": {"least": 0.9}})", "unknown rule"},
      {R"({"pose.recall": {"min": "high"}})", "must be a number"},
      {R"([1, 2])", "JSON object"},
      {R"({"pose.recall": )", "thresholds"}};
  int k = 0;
  for (const auto& [text, why] : bad) {
    const std::string file = dir_->Write("bad" + std::to_string(k++) + ".json", text);
    const auto r = testing::RunCli(base + " --thresholds " + file);
    EXPECT_EQ(r.code, 3) << text << ": " << r.out;
    EXPECT_NE(r.out.find(why), std::string::npos) << text << ": " << r.out;
  }
  const auto no_metrics = testing::RunCli(base + " --baseline " + dir_->Write("nm.json", "{}"));
  EXPECT_EQ(no_metrics.code, 3) << no_metrics.out;
  EXPECT_NE(no_metrics.out.find("no \"metrics\""), std::string::npos) << no_metrics.out;
  // Results of another dataset.
  ASSERT_EQ(testing::RunCli("generate --out " + dir_->File("other") + " --scenes 1 --seed 78").code, 0);
  const auto other = testing::RunCli("evaluate --dataset " + dir_->File("other") + " --results " +
                                     dir_->File("good"));
  EXPECT_EQ(other.code, 3) << other.out;
  EXPECT_NE(other.out.find("another dataset"), std::string::npos) << other.out;
}

}  // namespace
}  // namespace stablegrasp
