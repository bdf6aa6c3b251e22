#include "perception/cell_calibration.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <numbers>

#include "core/error.h"
#include "core/stats.h"
#include "simulation/scene.h"
#include "perception/intrinsics_calibration.h"
#include "perception/tag_detection.h"

namespace stablegrasp::perception {
namespace {

const std::vector<geometry::PreparedModel>& Closures() {
  static const std::vector<geometry::PreparedModel> models = simulation::PrepareCatalogue("closures");
  return models;
}

struct Shot {
  datasets::Scene scene;
  core::GrayImage gray;
};

Shot Render(uint64_t seed, simulation::SceneParams p = {}) {
  core::Rng rng(seed);
  Shot s{simulation::ComposeScene(Closures(), p, rng), {}};
  simulation::DepthNoiseParams none;
  none.enabled = false;
  s.gray = simulation::RenderScene(s.scene, Closures(), none, rng, p.gray_blur_px, p.gray_noise).gray;
  return s;
}

using core::Median;

class CalibrationAccuracy : public ::testing::TestWithParam<std::string> {};

TEST_P(CalibrationAccuracy, SubMillimetreAndHundredthsOfADegreeWithEightTags) {
  const TagDetector detector;
  std::vector<double> te, re;
  for (uint64_t seed = 1; seed <= 8; ++seed) {
    simulation::SceneParams p;
    p.camera = GetParam();  // noise (2 grey levels) and blur (0.6 px) are on by default
    const Shot shot = Render(seed, p);
    const CellCalibration c =
        CalibrateCell(detector.Detect(shot.gray), shot.scene.board, shot.scene.camera);
    ASSERT_TRUE(c.solved) << c.reason;
    EXPECT_TRUE(c.reliable) << c.reason;
    EXPECT_GE(c.tags_used.size(), 4u);
    te.push_back((c.X_CK.translation() - shot.scene.X_CK.translation()).norm());
    re.push_back(Eigen::AngleAxisd(c.X_CK.linear() * shot.scene.X_CK.linear().transpose()).angle());
    // The reported uncertainty is of the right size: the error is within 4 sigma.
    EXPECT_LT(te.back(), 4 * c.position_sigma.norm() + 1e-4);
  }
  EXPECT_LT(Median(te), 0.5e-3);
  EXPECT_LT(Median(re) * 180 / std::numbers::pi, 0.05);
}
INSTANTIATE_TEST_SUITE_P(Cameras, CalibrationAccuracy, ::testing::Values("640x480", "1280x720"));

TEST(Calibration, LensDistortionIsRemovedFromTheCorners) {
  simulation::SceneParams p;
  p.distortion = true;
  const Shot shot = Render(21, p);
  const TagDetections d = TagDetector().Detect(shot.gray);
  const CellCalibration with = CalibrateCell(d, shot.scene.board, shot.scene.camera);
  core::CameraIntrinsics pinhole = shot.scene.camera;
  pinhole.distortion = {0, 0, 0, 0, 0};
  const CellCalibration without = CalibrateCell(d, shot.scene.board, pinhole);
  ASSERT_TRUE(with.solved && without.solved);
  const double e_with = (with.X_CK.translation() - shot.scene.X_CK.translation()).norm();
  const double e_without = (without.X_CK.translation() - shot.scene.X_CK.translation()).norm();
  EXPECT_LT(e_with, 0.5e-3);
  EXPECT_LT(with.rms_px, 0.5 * without.rms_px);
  EXPECT_LT(e_with, e_without);
}

TEST(Calibration, NoTagsOrForeignTagsAreReportedNotSolved) {
  const core::GrayImage blank(640, 480, 128);
  const datasets::TagBoard board = datasets::MakeTagGrid(2, 4, 0.05, 0.14, 0.25);
  const core::CameraIntrinsics k = core::CameraIntrinsics::Preset("640x480");
  const CellCalibration none = CalibrateCell(TagDetector().Detect(blank), board, k);
  EXPECT_FALSE(none.solved);
  EXPECT_EQ(none.reason, "no tag in view");

  const Shot shot = Render(3);
  const datasets::TagBoard other = datasets::MakeTagGrid(1, 2, 0.05, 0.1, 0.1, "tag36h11", 100);
  const CellCalibration foreign =
      CalibrateCell(TagDetector().Detect(shot.gray), other, shot.scene.camera);
  EXPECT_FALSE(foreign.solved);
  EXPECT_NE(foreign.reason.find("on the board"), std::string::npos) << foreign.reason;
  EXPECT_EQ(foreign.tags_ignored.size(), 8u);
}

TEST(Calibration, ASingleSmallFarTagIsNeverSilentlyTrusted) {
  simulation::SceneParams p;
  p.tag_size = 0.02;
  p.min_height = p.max_height = 1.0;
  p.max_tilt_deg = 3;
  int flagged = 0, solved = 0;
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    const Shot shot = Render(40 + seed, p);
    datasets::TagBoard one = shot.scene.board;
    one.tags.resize(1);
    const CellCalibration c =
        CalibrateCell(TagDetector().Detect(shot.gray), one, shot.scene.camera);
    if (!c.solved) continue;
    ++solved;
    if (!c.reliable) {
      ++flagged;
      EXPECT_FALSE(c.reason.empty());
    }
  }
  EXPECT_GT(solved, 0);
  EXPECT_EQ(flagged, solved);
}

TEST(Calibration, InvalidBoardsThrow) {
  datasets::TagBoard board = datasets::MakeTagGrid(1, 2, 0.05, 0.1, 0.1);
  const core::CameraIntrinsics k = core::CameraIntrinsics::Preset("640x480");
  board.tags[1].id = board.tags[0].id;
  EXPECT_THROW(CalibrateCell({}, board, k), core::InputError);
  board = datasets::MakeTagGrid(1, 2, 0.05, 0.1, 0.1);
  board.tag_size = 0;
  EXPECT_THROW(CalibrateCell({}, board, k), core::InputError);
  core::CameraIntrinsics bad = k;
  bad.fx = std::nan("");
  EXPECT_THROW(CalibrateCell({}, datasets::MakeTagGrid(1, 2, 0.05, 0.1, 0.1), bad),
               core::InputError);
}

TEST(Calibration, IntrinsicsFromSeveralViewsRecoverTheCamera) {
  std::vector<TagDetections> views;
  core::CameraIntrinsics truth;
  datasets::TagBoard board;
  const TagDetector detector;
  for (uint64_t seed = 1; seed <= 8; ++seed) {
    simulation::SceneParams p;
    p.max_tilt_deg = 35;  // varied views constrain the focal length
    p.min_height = 0.6, p.max_height = 0.8;
    p.min_objects = p.max_objects = 1;
    const Shot shot = Render(60 + seed, p);
    truth = shot.scene.camera;
    board = shot.scene.board;
    views.push_back(detector.Detect(shot.gray));
  }
  const IntrinsicsCalibration r = CalibrateIntrinsics(views, board, 640, 480, false);
  ASSERT_TRUE(r.solved) << r.reason;
  EXPECT_NEAR(r.camera.fx, truth.fx, 0.01 * truth.fx);
  EXPECT_NEAR(r.camera.fy, truth.fy, 0.01 * truth.fy);
  EXPECT_NEAR(r.camera.cx, truth.cx, 5);
  EXPECT_NEAR(r.camera.cy, truth.cy, 5);
  EXPECT_LT(r.rms_px, 0.5);
  EXPECT_FALSE(CalibrateIntrinsics({views[0]}, board, 640, 480).solved);
}

}  // namespace
}  // namespace stablegrasp::perception
