#include "perception/segmentation.h"

#include <gtest/gtest.h>

#include <map>
#include <stdexcept>
#include <vector>

#include "core/error.h"
#include "geometry/raycaster.h"
#include "simulation/scene.h"
#include "simulation/sensor_noise.h"
#include "perception/depth_grid.h"
#include "geometry/primitives.h"
#include "tests/catalogue.h"

namespace stablegrasp::perception {
namespace {

const std::vector<geometry::PreparedModel>& Models() { return testing::Catalogue(); }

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
    simulation::SceneParams sp;
    sp.min_objects = 2, sp.max_objects = 5;
    sp.min_gap = 0.012;  // clearly separated
    core::Rng rng(seed);
    const datasets::Scene scene = simulation::ComposeScene(Models(), sp, rng);
    simulation::DepthNoiseParams noise;
    noise.enabled = GetParam();
    const datasets::SceneFrame frame = simulation::RenderScene(scene, Models(), noise, rng);
    SegmentationParams with_normals;
    with_normals.compute_normals = true;
    const Segmentation seg =
        SegmentScene(frame.depth, scene.camera, scene.X_CK, ForBelt(scene.belt, with_normals));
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

// Pixels of the points above the plane that no surface reached keep a label of their own, one per
// continuous piece (a lone pixel whose depth jumps from its neighbours is a piece); labelled and
// non-member pixels are left as they are.
TEST(LabelUnreached, EachContinuousPieceLeftUnlabelledGetsALabelOfItsOwn) {
  core::CameraIntrinsics camera = core::CameraIntrinsics::Preset("640x480");
  camera.width = 8, camera.height = 1;
  core::DepthImage depth(8, 1, 0.5f);
  depth.at(5, 0) = 0.8f;  // a jump: no neighbour is continuous with it
  const detail::DepthGrid g = detail::MakeDepthGrid(depth, camera);
  const detail::Continuity continuous(g, SensorProfile{}, 78);
  const std::vector<uint8_t> member{1, 1, 1, 1, 1, 1, 1, 0};
  std::vector<int> label{0, 0, -1, -1, -1, -1, -1, -1};
  EXPECT_EQ(detail::LabelUnreached(g, continuous, member, label, 1), 4);
  EXPECT_EQ(label, (std::vector<int>{0, 0, 1, 1, 1, 2, 3, -1}));
  EXPECT_EQ(detail::LabelUnreached(g, continuous, member, label, 4), 4);  // nothing left
}

TEST(Segmentation, EmptyDepthAndNoBeltAreReported) {
  const core::CameraIntrinsics k = core::CameraIntrinsics::Preset("640x480");
  // Camera 0.8 m above the cell origin looking straight down (x right = cell x, y down = -y).
  core::Pose X_CK = core::Pose::Identity();
  X_CK.linear() << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  X_CK.translation() = Eigen::Vector3d(0, 0, 0.8);
  const Segmentation empty = SegmentScene(core::DepthImage(k.width, k.height, 0.0f), k, X_CK);
  EXPECT_FALSE(empty.belt_found);
  EXPECT_EQ(empty.reason, "no valid depth pixels");
  // A wall (a plane seen edge-on from the cell: vertical) only: no near-horizontal plane.
  core::Pose X_CK_wall = core::Pose::Identity();
  X_CK_wall.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;  // optical axis along the cell's x
  const Segmentation none =
      SegmentScene(core::DepthImage(k.width, k.height, 0.9f), k, X_CK_wall);
  EXPECT_FALSE(none.belt_found);
  EXPECT_NE(none.reason.find("no belt"), std::string::npos);
  EXPECT_THROW(SegmentScene(core::DepthImage(320, 240, 0.9f), k, X_CK), core::InputError);
}


// A table with three boxes: B stacked on A, and C (taller) touching A's side. Seen obliquely.
struct BoxScene {
  core::CameraIntrinsics camera = core::CameraIntrinsics::Preset("640x480");
  core::Pose X_CK;
  geometry::RenderedView view;
};
core::Pose Translation(double x, double y, double z) {
  core::Pose X = core::Pose::Identity();
  X.translation() = Eigen::Vector3d(x, y, z);
  return X;
}
BoxScene MakeBoxScene(const Eigen::Vector3d& eye) {
  BoxScene s;
  const Eigen::Vector3d z = (-eye).normalized();
  const Eigen::Vector3d x = (Eigen::Vector3d::UnitX() - z.x() * z).normalized();
  s.X_CK.linear() << x, z.cross(x), z;
  s.X_CK.translation() = eye;
  geometry::Raycaster caster;
  caster.Add(geometry::MakeBox({2.0, 2.0, 0.02}), Translation(0, 0, -0.01));        // 0: table
  caster.Add(geometry::MakeBox({0.16, 0.12, 0.06}), Translation(0, 0, 0.03));       // 1: A
  caster.Add(geometry::MakeBox({0.08, 0.07, 0.05}), Translation(0.02, 0, 0.085));   // 2: B on A
  caster.Add(geometry::MakeBox({0.06, 0.10, 0.10}), Translation(0.11, 0.0, 0.05));  // 3: C by A
  caster.Commit();
  s.view = geometry::RenderView(caster, s.camera, s.X_CK);
  return s;
}
core::Image<int32_t> BoxTruth(const geometry::RenderedView& view, const core::DepthImage& depth) {
  core::Image<int32_t> t(view.labels.width, view.labels.height, 0);
  for (size_t i = 0; i < t.data.size(); ++i)
    t.data[i] = view.labels.data[i] >= 1 && depth.data[i] > 0 ? view.labels.data[i] : 0;
  return t;
}

class StackedBoxes : public ::testing::TestWithParam<bool> {};

TEST_P(StackedBoxes, CreasesCutTheStackAndTheTouchingBoxWhileTheClusterHoldsThemAll) {
  const BoxScene s = MakeBoxScene({0.05, -0.45, 0.75});
  core::DepthImage depth = s.view.depth;
  if (GetParam()) {
    core::Rng rng(5);
    depth = simulation::ApplyDepthNoise(s.view, s.camera, simulation::DepthNoiseParams{}, rng);
  }
  SegmentationParams with_normals;
  with_normals.method = "crease";
  with_normals.compute_normals = true;
  const Segmentation seg = SegmentScene(depth, s.camera, s.X_CK, with_normals);
  ASSERT_TRUE(seg.belt_found) << seg.reason;
  ASSERT_EQ(seg.clusters.size(), 1u);  // the three boxes touch
  const core::Image<int32_t> truth = BoxTruth(s.view, depth);
  // Every box is one segment of its own: matched at IoU >= 0.8, none merged with another.
  std::map<int, int> size;
  for (int l : truth.data) if (l > 0) ++size[l];
  ASSERT_EQ(size.size(), 3u);
  for (const auto& [box, pixels] : size) {
    std::map<int, int> overlap;
    for (size_t i = 0; i < truth.data.size(); ++i)
      if (truth.data[i] == box && seg.segment_labels.data[i] > 0) ++overlap[seg.segment_labels.data[i]];
    int best = 0, best_n = 0;
    for (const auto& [l, n] : overlap) if (n > best_n) best = l, best_n = n;
    ASSERT_GT(best, 0) << "box " << box;
    int predicted = 0;
    for (int l : seg.segment_labels.data) predicted += l == best ? 1 : 0;
    const double iou = static_cast<double>(best_n) / (pixels + predicted - best_n);
    EXPECT_GE(iou, 0.8) << "box " << box << (GetParam() ? " (noise)" : "");
  }
  // Without the crease cut, the three are one surface: the test can fail.
  SegmentationParams no_creases;
  no_creases.method = "crease";
  no_creases.cut_creases = false;
  const Segmentation merged = SegmentScene(depth, s.camera, s.X_CK, no_creases);
  EXPECT_EQ(merged.segments.size(), 1u);
  // The cluster's normals face the camera and are unit.
  for (int i = 0; i < seg.clusters[0].size(); ++i) {
    EXPECT_NEAR(seg.clusters[0].normals.col(i).norm(), 1, 1e-6);
    EXPECT_GE(seg.clusters[0].normals.col(i).dot(s.X_CK.translation() - seg.clusters[0].points.col(i)), -1e-6);
  }
}
INSTANTIATE_TEST_SUITE_P(Noise, StackedBoxes, ::testing::Values(false, true));

// Best IoU of truth label `box` with any segment.
double BestSegmentIoU(const core::Image<int32_t>& truth, const Segmentation& seg, int box) {
  std::map<int, int> overlap;
  int pixels = 0;
  for (size_t i = 0; i < truth.data.size(); ++i) {
    if (truth.data[i] != box) continue;
    ++pixels;
    if (seg.segment_labels.data[i] > 0) ++overlap[seg.segment_labels.data[i]];
  }
  double best = 0;
  for (const auto& [l, n] : overlap) {
    int predicted = 0;
    for (int q : seg.segment_labels.data) predicted += q == l ? 1 : 0;
    best = std::max(best, static_cast<double>(n) / (pixels + predicted - n));
  }
  return best;
}

// Parts of 4 and 10 mm: a chip lying flat (4 mm high, under the default 6 mm minimum height) and
// a 10 mm wide part standing between two tall boxes (the default 12 mm crease arm reaches across
// it onto their tops, so all of it lies behind the chord). The defaults lose both; the thresholds
// fitted to the parts' sizes (ForParts) keep each as a segment of its own.
// Bounded resources (issue #15 item 4): 230,400 isolated one-pixel spikes on the belt (every
// other pixel in x and y of a 1280 x 720 scan, 20 mm up), 57,600 blocks of 2 x 2 pixels and
// 57,600 of 3 x 3, 30 mm up, each leave the belt found and no cluster for registration (none is
// product-sized), in well under a second each.
TEST(Segmentation, HundredsOfThousandsOfTinyBumpsLeaveNoCluster) {
  const core::CameraIntrinsics k = core::CameraIntrinsics::Preset("1280x720");
  core::Pose X_CK = core::Pose::Identity();
  X_CK.linear() << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  X_CK.translation() = Eigen::Vector3d(0, 0, 0.8);
  core::DepthImage depth(k.width, k.height, 0.8f);
  int spikes = 0;
  for (int y = 0; y < k.height; y += 2)
    for (int x = 0; x < k.width; x += 2) depth.at(x, y) = 0.78f, ++spikes;
  ASSERT_EQ(spikes, 230400);
  const Segmentation seg = SegmentScene(depth, k, X_CK);
  EXPECT_TRUE(seg.belt_found) << seg.reason;
  EXPECT_TRUE(seg.clusters.empty()) << seg.clusters.size();
  core::DepthImage blocks(k.width, k.height, 0.8f);
  for (int y = 0; y + 1 < k.height; y += 4)
    for (int x = 0; x + 1 < k.width; x += 4)
      for (int d = 0; d < 4; ++d) blocks.at(x + d % 2, y + d / 2) = 0.77f;
  const Segmentation b = SegmentScene(blocks, k, X_CK);
  EXPECT_TRUE(b.belt_found) << b.reason;
  EXPECT_TRUE(b.clusters.empty()) << b.clusters.size();
  // 3 x 3 blocks 4 pixels apart.
  core::DepthImage nine(k.width, k.height, 0.8f);
  for (int y = 0; y + 2 < k.height; y += 4)
    for (int x = 0; x + 2 < k.width; x += 4)
      for (int d = 0; d < 9; ++d) nine.at(x + d % 3, y + d / 3) = 0.77f;
  const Segmentation n = SegmentScene(nine, k, X_CK);
  EXPECT_TRUE(n.belt_found) << n.reason;
  EXPECT_TRUE(n.clusters.empty()) << n.clusters.size();
  std::printf("dropped: one-pixel %d, 2x2 %d, 3x3 %d\n", seg.small_clusters_dropped,
              b.small_clusters_dropped, n.small_clusters_dropped);
}

TEST(Segmentation, ThresholdsFittedToSmallPartsKeepThem) {
  BoxScene s;
  const Eigen::Vector3d eye(0.0, -0.12, 0.5);
  const Eigen::Vector3d z = (Eigen::Vector3d(0, 0, 0) - eye).normalized();
  const Eigen::Vector3d x = (Eigen::Vector3d::UnitX() - z.x() * z).normalized();
  s.X_CK.linear() << x, z.cross(x), z;
  s.X_CK.translation() = eye;
  geometry::Raycaster caster;
  caster.Add(geometry::MakeBox({2.0, 2.0, 0.02}), Translation(0, 0, -0.01));          // 0: table
  caster.Add(geometry::MakeBox({0.012, 0.012, 0.004}), Translation(-0.06, 0, 0.002));  // 1: chip
  caster.Add(geometry::MakeBox({0.010, 0.03, 0.03}), Translation(0.04, 0, 0.015));    // 2: narrow
  caster.Add(geometry::MakeBox({0.04, 0.04, 0.07}), Translation(0.0145, 0, 0.035));   // 3, 4: tall
  caster.Add(geometry::MakeBox({0.04, 0.04, 0.07}), Translation(0.0655, 0, 0.035));
  caster.Commit();
  s.view = geometry::RenderView(caster, s.camera, s.X_CK);
  const core::Image<int32_t> truth = BoxTruth(s.view, s.view.depth);
  SegmentationParams defaults;
  defaults.method = "crease";  // the crease arm's fitting; the convex segmenter's patches below
  defaults.sensor = SensorProfile::Named("ideal");
  const PartSizes parts{.thinnest = 0.004, .narrowest = 0.010, .smallest_face = 0.012 * 0.012,
                        .largest = 0.09};
  const SegmentationParams fitted = ForParts(parts, defaults);
  EXPECT_DOUBLE_EQ(fitted.min_height, 0.002);
  EXPECT_DOUBLE_EQ(fitted.crease_arm, 0.005);
  const Segmentation lost = SegmentScene(s.view.depth, s.camera, s.X_CK, defaults);
  const Segmentation kept = SegmentScene(s.view.depth, s.camera, s.X_CK, fitted);
  ASSERT_TRUE(kept.belt_found) << kept.reason;
  for (const int part : {1, 2}) {
    EXPECT_LT(BestSegmentIoU(truth, lost, part), 0.5) << "part " << part << " with the defaults";
    EXPECT_GE(BestSegmentIoU(truth, kept, part), 0.8) << "part " << part << " fitted";
  }
  for (const int box : {3, 4}) EXPECT_GE(BestSegmentIoU(truth, kept, box), 0.8) << "box " << box;
  // The convex segmenter with the fitted sizes keeps the chip and the boxes too (the narrow part
  // between the tall boxes it joins to one of them in part).
  SegmentationParams convex = fitted;
  convex.method = "convex";
  const Segmentation patches = SegmentScene(s.view.depth, s.camera, s.X_CK, convex);
  for (const int part : {1, 3, 4}) EXPECT_GE(BestSegmentIoU(truth, patches, part), 0.8) << part;
  // Parts of 20 mm and more leave the defaults as they are.
  const SegmentationParams same =
      ForParts({.thinnest = 0.02, .narrowest = 0.024, .smallest_face = 4e-4, .largest = 0.2});
  EXPECT_EQ(same.min_height, SegmentationParams{}.min_height);
  EXPECT_EQ(same.crease_arm, SegmentationParams{}.crease_arm);
  EXPECT_EQ(same.min_segment_area, SegmentationParams{}.min_segment_area);
  EXPECT_EQ(same.max_height, SegmentationParams{}.max_height);
}

// Three clusters of 1, 2 and 3 points (x = the cluster's index), four surfaces: merging the
// third into the first moves its points and its surface to the first and removes it; merging the
// first into the second (a > b) leaves the union where the second was, and the clusters after
// the removed one move down.
TEST(Segmentation, MergeClustersJoinsTwoAndRenumbersTheRest) {
  auto cloud = [](int cluster, int n) {
    Cloud c;
    c.points = core::Points3::Constant(3, n, cluster);
    for (int i = 0; i < n; ++i) c.pixels.push_back(10 * cluster + i);
    return c;
  };
  Segmentation s;
  s.clusters = {cloud(0, 1), cloud(1, 2), cloud(2, 3)};
  s.segments.resize(4);
  s.segments[0].cluster = 0, s.segments[1].cluster = 1, s.segments[2].cluster = 2;
  s.segments[3].cluster = 2;
  EXPECT_EQ(MergeClusters(s, 0, 2), 0);
  ASSERT_EQ(s.clusters.size(), 2u);
  EXPECT_EQ(s.clusters[0].size(), 4);
  EXPECT_EQ(s.clusters[0].pixels, (std::vector<int>{0, 20, 21, 22}));
  EXPECT_EQ(s.clusters[0].points(0, 3), 2);
  EXPECT_EQ(s.clusters[0].normals.cols(), 0);  // neither had normals
  EXPECT_EQ(s.clusters[1].size(), 2);
  EXPECT_EQ(s.segments[0].cluster, 0);
  EXPECT_EQ(s.segments[1].cluster, 1);
  EXPECT_EQ(s.segments[2].cluster, 0);
  EXPECT_EQ(s.segments[3].cluster, 0);
  EXPECT_EQ(MergeClusters(s, 1, 0), 0);  // a > b: the union (second's points first) at 0
  ASSERT_EQ(s.clusters.size(), 1u);
  EXPECT_EQ(s.clusters[0].pixels, (std::vector<int>{10, 11, 0, 20, 21, 22}));
  for (const Segment& seg : s.segments) EXPECT_EQ(seg.cluster, 0);
  EXPECT_THROW(MergeClusters(s, 0, 0), std::out_of_range);
  EXPECT_THROW(MergeClusters(s, 0, 1), std::out_of_range);
}

TEST(PointCloud, ConcatenateKeepsNormalsOnlyWhenBothHaveThem) {
  Cloud a, b;
  a.points = core::Points3::Zero(3, 2), a.normals = core::Points3::Ones(3, 2), a.pixels = {1, 2};
  b.points = core::Points3::Ones(3, 1), b.pixels = {3};
  const Cloud ab = Concatenate(a, b);
  EXPECT_EQ(ab.size(), 3);
  EXPECT_EQ(ab.normals.cols(), 0);
  EXPECT_EQ(ab.pixels, (std::vector<int>{1, 2, 3}));
  b.normals = core::Points3::Constant(3, 1, 2);
  const Cloud both = Concatenate(a, b);
  ASSERT_EQ(both.normals.cols(), 3);
  EXPECT_EQ(both.normals(0, 2), 2);
  EXPECT_EQ(both.points(0, 2), 1);
}

TEST(PlaneFrame, RecoversTheTableFromTheDepthAlone) {
  const BoxScene s = MakeBoxScene({0.1, -0.5, 0.7});
  core::Rng rng(9);
  const core::DepthImage depth =
      simulation::ApplyDepthNoise(s.view, s.camera, simulation::DepthNoiseParams{}, rng);
  const PlaneFrame f = EstimatePlaneFrame(depth, s.camera);
  ASSERT_TRUE(f.found) << f.reason;
  // The table's normal in the camera frame, and the camera's height above it.
  const Eigen::Vector3d n_true = s.X_CK.linear().transpose() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d n_est = f.X_CK.linear().transpose() * Eigen::Vector3d::UnitZ();
  EXPECT_LT(std::acos(std::min(1.0, n_true.dot(n_est))) * 180 / M_PI, 0.5);
  EXPECT_NEAR(f.X_CK.translation().z(), 0.7, 0.003);
  // Segmenting in that frame finds the plane at z = 0.
  const Segmentation seg = SegmentScene(depth, s.camera, f.X_CK);
  ASSERT_TRUE(seg.belt_found);
  EXPECT_LT(std::abs(seg.plane.w()), 0.002);
  EXPECT_EQ(seg.clusters.size(), 1u);
  // No plane in view: a clear reason.
  const PlaneFrame none = EstimatePlaneFrame(core::DepthImage(640, 480, 0.0f), s.camera);
  EXPECT_FALSE(none.found);
  EXPECT_FALSE(none.reason.empty());
}

}  // namespace
}  // namespace stablegrasp::perception
