#include "perception/segmentation.h"

#include <gtest/gtest.h>

#include <map>

#include "core/error.h"
#include "datasets/scene.h"

namespace stablegrasp::perception {
namespace {

const std::vector<datasets::PreparedModel>& Models() {
  static const std::vector<datasets::PreparedModel> models = datasets::PrepareCatalogue("all");
  return models;
}

TEST(PointCloud, BackProjectionInvertsTheProjection) {
  const core::CameraIntrinsics k = core::CameraIntrinsics::Preset("640x480");
  core::DepthImage depth(k.width, k.height, 0.0f);
  depth.at(100, 200) = 0.75f;
  depth.at(5, 7) = std::nanf("");
  const Cloud c = DepthToCloud(depth, k);
  ASSERT_EQ(c.size(), 1);
  EXPECT_EQ(c.pixels[0], 200 * k.width + 100);
  EXPECT_NEAR((k.Project(c.points.col(0)) - Eigen::Vector2d(100, 200)).norm(), 0, 1e-9);
  EXPECT_NEAR(c.points(2, 0), 0.75, 1e-7);
  EXPECT_THROW(DepthToCloud(core::DepthImage(320, 240), k), core::InputError);
}

struct Case {
  bool noise;
};

class SegmentGenerated : public ::testing::TestWithParam<bool> {};

TEST_P(SegmentGenerated, OneCleanClusterPerSeparatedProductAndTheBeltAtZero) {
  int scenes = 0, exact = 0;
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    datasets::SceneParams sp;
    sp.min_objects = 2, sp.max_objects = 5;
    sp.min_gap = 0.012;  // clearly separated
    core::Rng rng(seed);
    const datasets::Scene scene = datasets::ComposeScene(Models(), sp, rng);
    datasets::DepthNoiseParams noise;
    noise.enabled = GetParam();
    const datasets::SceneFrame frame = datasets::RenderScene(scene, Models(), noise, rng);
    const Cloud cloud_C = Transform(DepthToCloud(frame.depth, scene.camera), scene.X_CK);
    const Segmentation seg = SegmentScene(cloud_C, scene.X_CK.translation());
    ASSERT_TRUE(seg.belt_found) << seg.reason;
    EXPECT_GT(seg.plane.z(), std::cos(0.5 * M_PI / 180));  // within half a degree of horizontal
    EXPECT_LT(std::abs(seg.plane.w()), 0.002);             // and at z = 0 within 2 mm
    ++scenes;
    // Visible objects (enough pixels) and the majority label of each cluster.
    std::map<int, int> visible;
    for (int l : frame.labels.data)
      if (l >= 0) ++visible[l];
    int expected = 0;
    for (const auto& [label, count] : visible) expected += count >= 60 ? 1 : 0;
    std::map<int, int> owners;
    for (const Cloud& c : seg.clusters) {
      std::map<int, int> votes;
      for (int px : c.pixels) ++votes[frame.labels.data[static_cast<size_t>(px)]];
      const auto best = std::max_element(votes.begin(), votes.end(),
                                         [](auto& a, auto& b) { return a.second < b.second; });
      EXPECT_GE(best->second, (GetParam() ? 0.9 : 0.99) * c.size()) << "cluster mixes products";
      EXPECT_GE(best->first, 0) << "cluster of belt points";
      ++owners[best->first];
      for (int i = 0; i < c.size(); ++i) {
        EXPECT_NEAR(c.normals.col(i).norm(), 1, 1e-6);
        EXPECT_GE(c.normals.col(i).dot(scene.X_CK.translation() - c.points.col(i)),
                  -1e-6);  // towards the camera
      }
    }
    const bool ok = static_cast<int>(seg.clusters.size()) == expected &&
                    static_cast<int>(owners.size()) == expected;
    if (!ok) {
      std::string msg = "seed " + std::to_string(seed) + ": " +
                        std::to_string(seg.clusters.size()) + " clusters, visible:";
      for (const auto& [label, count] : visible)
        msg += " " + std::to_string(label) + "=" + std::to_string(count);
      for (const auto& c : seg.clusters) msg += " [" + std::to_string(c.size()) + "]";
      RecordProperty("mismatch_" + std::to_string(seed), msg);
      std::printf("%s\n", msg.c_str());
    }
    exact += ok ? 1 : 0;
  }
  EXPECT_GE(exact, scenes - 1) << "scenes with exactly one cluster per visible product";
}
INSTANTIATE_TEST_SUITE_P(Noise, SegmentGenerated, ::testing::Values(false, true));

TEST(Segmentation, EmptyDepthAndNoBeltAreReported) {
  const core::CameraIntrinsics k = core::CameraIntrinsics::Preset("640x480");
  const Segmentation empty =
      SegmentScene(DepthToCloud(core::DepthImage(k.width, k.height, 0.0f), k), {0, 0, 1});
  EXPECT_FALSE(empty.belt_found);
  EXPECT_EQ(empty.reason, "no valid depth pixels");
  // A wall (vertical plane) only: no near-horizontal plane.
  Cloud wall;
  wall.points.resize(3, 2000);
  for (int i = 0; i < 2000; ++i)
    wall.points.col(i) = Eigen::Vector3d(0.3, -0.2 + 0.0002 * i, 0.01 * (i % 37));
  wall.pixels.assign(2000, 0);
  const Segmentation none = SegmentScene(wall, {0, 0, 1});
  EXPECT_FALSE(none.belt_found);
  EXPECT_NE(none.reason.find("no belt"), std::string::npos);
}

}  // namespace
}  // namespace stablegrasp::perception
