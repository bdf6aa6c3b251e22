// The convexity-based grouping against analytic junctions and rendered scenes whose truth is
// known (each box, the inside and the outside of a bowl), the support relations of a stack, the
// grey image's cut between boxes depth cannot part, and PCL's LCCP as the baseline on the same
// scene.

#include "perception/convex_segments.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>

#include "core/random.h"
#include "simulation/products.h"
#include "geometry/raycaster.h"
#include "simulation/sensor_noise.h"
#include "perception/segmentation.h"
#include "geometry/primitives.h"

namespace stablegrasp::perception {
namespace {

Patch At(const Eigen::Vector3d& c, const Eigen::Vector3d& n) {
  return Patch{.pixels = 100, .centroid = c, .normal = n.normalized()};
}

// A box's edge seen from outside (top face and front face): convex. A floor meeting a wall:
// concave. Coplanar, and concave by less than the tolerance: joined. Two parallel patches a
// centimetre apart: a step. Patches side by side along their planes' intersection line: the
// sanity criterion (convexity undefined).
TEST(ClassifyJunction, ConvexConcaveStepAndSingularAsLccpDefinesThem) {
  const Patch top = At({0, 0.01, 0}, {0, 0, 1}), front = At({0, 0, -0.01}, {0, -1, 0});
  EXPECT_EQ(ClassifyJunction(top, front), Junction::kConvex);
  EXPECT_EQ(ClassifyJunction(front, top), Junction::kConvex);  // symmetric
  const Patch floor = At({0, 0.01, 0}, {0, 0, 1}), wall = At({0, 0, 0.01}, {0, 1, 0});
  EXPECT_EQ(ClassifyJunction(floor, wall), Junction::kConcave);
  EXPECT_EQ(ClassifyJunction(wall, floor), Junction::kConcave);
  EXPECT_EQ(ClassifyJunction(floor, At({0.02, 0.01, 0}, {0, 0, 1})), Junction::kConvex);
  // Turned 10 degrees towards each other about x (concave), within the 15-degree tolerance.
  const double t = 10 * std::numbers::pi / 180;
  const Patch left = At({0, -0.01, 0}, {0, std::sin(t / 2), std::cos(t / 2)}),
              right = At({0, 0.01, 0}, {0, -std::sin(t / 2), std::cos(t / 2)});
  EXPECT_EQ(ClassifyJunction(left, right), Junction::kConvex);
  ConvexParams strict;
  strict.concavity_tolerance_deg = 5;
  EXPECT_EQ(ClassifyJunction(left, right, strict), Junction::kConcave);
  EXPECT_EQ(ClassifyJunction(floor, At({0, 0.03, 0.01}, {0, 0, 1})), Junction::kStep);
  ConvexParams no_step;
  no_step.step_check = false;
  EXPECT_EQ(ClassifyJunction(floor, At({0, 0.03, 0.01}, {0, 0, 1}), no_step), Junction::kConvex);
  // Normals turned 60 degrees about x; the patches lie along x, the intersection line's direction.
  const double s = 60 * std::numbers::pi / 180;
  const Patch a = At({0.01, 0, 0}, {0, 0, 1}), b = At({-0.01, 0, 0}, {0, -std::sin(s), std::cos(s)});
  EXPECT_EQ(ClassifyJunction(a, b, no_step), Junction::kSingular);
  no_step.sanity_check = false;
  EXPECT_NE(ClassifyJunction(a, b, no_step), Junction::kSingular);
}

// MeasurePatches: a tilted plane's points give its normal (turned along the pixels'), a patch of
// fewer than 6 points the mean pixel normal.
TEST(MeasurePatches, PlaneNormalsFromThePointsAndTheirSide) {
  std::vector<Eigen::Vector3f> point, normal;
  std::vector<int> label;
  const Eigen::Vector3f n = Eigen::Vector3f(0.3f, -0.2f, 1).normalized();
  const Eigen::Vector3f u = n.unitOrthogonal(), v = n.cross(u);
  for (int i = 0; i < 50; ++i) {
    point.push_back(0.01f * (i % 7) * u + 0.01f * (i / 7) * v + Eigen::Vector3f(0, 0, 0.5f));
    normal.push_back(n), label.push_back(0);
  }
  for (int i = 0; i < 3; ++i) point.push_back(Eigen::Vector3f::Zero()), normal.push_back(-n), label.push_back(1);
  label.push_back(-1), point.push_back(Eigen::Vector3f::Ones()), normal.push_back(n);
  const std::vector<Patch> p = MeasurePatches(point, normal, label, 2);
  ASSERT_EQ(p.size(), 2u);
  EXPECT_EQ(p[0].pixels, 50);
  EXPECT_NEAR(p[0].normal.dot(n.cast<double>()), 1, 1e-6);
  EXPECT_NEAR(p[0].centroid.z(), 0.5 + (0.03 * u.z() + 0.03 * v.z()), 0.01);
  EXPECT_EQ(p[1].pixels, 3);
  EXPECT_NEAR(p[1].normal.dot(-n.cast<double>()), 1, 1e-6);
}

core::Pose Translation(double x, double y, double z) {
  core::Pose X = core::Pose::Identity();
  X.translation() = Eigen::Vector3d(x, y, z);
  return X;
}

/// A camera at `eye` looking at the cell's origin.
core::Pose LookAt(const Eigen::Vector3d& eye) {
  core::Pose X_CK = core::Pose::Identity();
  const Eigen::Vector3d z = (-eye).normalized();
  const Eigen::Vector3d x = (Eigen::Vector3d::UnitX() - z.x() * z).normalized();
  X_CK.linear() << x, z.cross(x), z;
  X_CK.translation() = eye;
  return X_CK;
}

/// The best IoU of truth label `id` (geometry id, 0 the table) with any segment.
double BestIoU(const geometry::RenderedView& view, const core::DepthImage& depth,
               const Segmentation& seg, int id) {
  std::map<int, int> overlap, size;
  int pixels = 0;
  for (size_t i = 0; i < depth.data.size(); ++i) {
    const int l = seg.segment_labels.data[i];
    if (l > 0) ++size[l];
    if (view.labels.data[i] != id || depth.data[i] <= 0) continue;
    ++pixels;
    if (l > 0) ++overlap[l];
  }
  double best = 0;
  for (const auto& [l, n] : overlap)
    best = std::max(best, static_cast<double>(n) / (pixels + size[l] - n));
  return best;
}

/// The truth label (geometry id) most of segment `k`'s pixels show.
int TruthOf(const geometry::RenderedView& view, const Segmentation& seg, int k) {
  std::map<int, int> votes;
  for (size_t i = 0; i < view.labels.data.size(); ++i)
    if (seg.segment_labels.data[i] == k + 1) ++votes[view.labels.data[i]];
  int best = -1, n = 0;
  for (const auto& [l, c] : votes)
    if (c > n) best = l, n = c;
  return best;
}

/// The segment (index) holding most of truth label `id`'s pixels, -1 for none.
int SegmentOf(const geometry::RenderedView& view, const Segmentation& seg, int id) {
  std::map<int, int> votes;
  for (size_t i = 0; i < view.labels.data.size(); ++i)
    if (view.labels.data[i] == id && seg.segment_labels.data[i] > 0)
      ++votes[seg.segment_labels.data[i]];
  int best = -1, n = 0;
  for (const auto& [l, c] : votes)
    if (c > n) best = l - 1, n = c;
  return best;
}

// A table with three boxes: B stacked on A, C (taller) touching A's side; each method cuts the
// stack and the touching box apart, with and without sensor noise.
struct StackScene {
  core::CameraIntrinsics camera = core::CameraIntrinsics::Preset("640x480");
  core::Pose X_CK = LookAt({0.05, -0.45, 0.75});
  geometry::RenderedView view;
  StackScene() {
    geometry::Raycaster caster;
    caster.Add(geometry::MakeBox({2.0, 2.0, 0.02}), Translation(0, 0, -0.01));
    caster.Add(geometry::MakeBox({0.16, 0.12, 0.06}), Translation(0, 0, 0.03));       // 1: A
    caster.Add(geometry::MakeBox({0.08, 0.07, 0.05}), Translation(0.02, 0, 0.085));   // 2: B on A
    caster.Add(geometry::MakeBox({0.06, 0.10, 0.10}), Translation(0.11, 0.0, 0.05));  // 3: C
    caster.Commit();
    view = geometry::RenderView(caster, camera, X_CK);
  }
};

class EveryMethod : public ::testing::TestWithParam<std::tuple<std::string, bool>> {};

TEST_P(EveryMethod, EachBoxOfAStackIsASegmentOfItsOwn) {
  const auto& [method, noise] = GetParam();
  const StackScene s;
  core::DepthImage depth = s.view.depth;
  if (noise) {
    core::Rng rng(5);
    depth = simulation::ApplyDepthNoise(s.view, s.camera, simulation::DepthNoiseParams{}, rng);
  }
  SegmentationParams p;
  p.method = method;
  const Segmentation seg = SegmentScene(depth, s.camera, s.X_CK, p);
  ASSERT_TRUE(seg.belt_found) << seg.reason;
  EXPECT_EQ(seg.method, method);
  ASSERT_EQ(seg.clusters.size(), 1u);  // the three touch
  // PCL's LCCP (the baseline, 30 mm supervoxels) joins C to A; the stacked B it cuts.
  for (int box = method == "lccp" ? 2 : 1; box <= (method == "lccp" ? 2 : 3); ++box)
    EXPECT_GE(BestIoU(s.view, depth, seg, box), 0.8) << method << " box " << box;
  if (method == "lccp") return;
  // B rests on A (on A's main segment and on any piece of A that B parts from it in the image),
  // A and C on the table; B and C are the top of the pile, A is not.
  const int a = SegmentOf(s.view, seg, 1), b = SegmentOf(s.view, seg, 2),
            c = SegmentOf(s.view, seg, 3);
  ASSERT_TRUE(a >= 0 && b >= 0 && c >= 0);
  const auto& sa = seg.segments[static_cast<size_t>(a)].support;
  const auto& sb = seg.segments[static_cast<size_t>(b)].support;
  const auto& sc = seg.segments[static_cast<size_t>(c)].support;
  ASSERT_FALSE(sb.rests_on.empty()) << method;
  EXPECT_NE(std::find(sb.rests_on.begin(), sb.rests_on.end(), a), sb.rests_on.end()) << method;
  for (int under : sb.rests_on) EXPECT_EQ(TruthOf(s.view, seg, under), 1) << method;
  EXPECT_EQ(sb.layer, 1);
  EXPECT_TRUE(sb.top);
  EXPECT_FALSE(sb.on_plane);
  EXPECT_TRUE(sa.on_plane && sc.on_plane) << method;
  EXPECT_TRUE(sa.rests_on.empty() && sc.rests_on.empty()) << method;
  EXPECT_FALSE(sa.top);
  EXPECT_TRUE(sc.top);
  EXPECT_EQ(sa.layer + sc.layer, 0);
}
INSTANTIATE_TEST_SUITE_P(Methods, EveryMethod,
                         ::testing::Combine(::testing::Values("convex", "lccp", "crease"),
                                            ::testing::Bool()));

/// A hemispherical bowl (radius r, wall t) opening up, resting on the table: its inside and its
/// outside as two meshes.
std::pair<core::TriangleMesh, core::TriangleMesh> Bowl(double r, double t) {
  auto cap = [](double radius, bool inward) {
    constexpr int kRings = 24, kSectors = 48;
    core::TriangleMesh m;
    m.vertices.resize(3, (kRings + 1) * kSectors);
    for (int i = 0; i <= kRings; ++i)
      for (int j = 0; j < kSectors; ++j) {
        const double polar = std::numbers::pi / 2 * i / kRings, az = 2 * std::numbers::pi * j / kSectors;
        m.vertices.col(i * kSectors + j) = radius * Eigen::Vector3d(std::sin(polar) * std::cos(az),
                                                                    std::sin(polar) * std::sin(az),
                                                                    -std::cos(polar));
      }
    std::vector<Eigen::Vector3i> f;
    for (int i = 0; i < kRings; ++i)
      for (int j = 0; j < kSectors; ++j) {
        const int a = i * kSectors + j, b = i * kSectors + (j + 1) % kSectors, c = a + kSectors,
                  d = b + kSectors;
        f.push_back(inward ? Eigen::Vector3i(a, c, b) : Eigen::Vector3i(a, b, c));
        f.push_back(inward ? Eigen::Vector3i(b, c, d) : Eigen::Vector3i(b, d, c));
      }
    m.faces.resize(3, static_cast<Eigen::Index>(f.size()));
    for (size_t k = 0; k < f.size(); ++k) m.faces.col(static_cast<Eigen::Index>(k)) = f[k];
    return m;
  };
  return {cap(r - t, true), cap(r, false)};
}

// A bowl's inside is smoothly concave: mostly one segment, where pure local convexity
// (smooth_concave off, as LCCP) cuts more of it off; a box beside it stays apart. (Not all of it:
// its steep walls, seen obliquely, lie far enough behind the crease test's chords to count as
// creases.)
TEST(ConvexSegments, ABowlsSmoothInsideIsOneSegment) {
  const core::CameraIntrinsics camera = core::CameraIntrinsics::Preset("640x480");
  const core::Pose X_CK = LookAt({0.0, -0.35, 0.55});
  geometry::Raycaster caster;
  caster.Add(geometry::MakeBox({2.0, 2.0, 0.02}), Translation(0, 0, -0.01));
  const auto [inside, outside] = Bowl(0.07, 0.004);
  caster.Add(inside, Translation(0, 0, 0.07));   // 1
  caster.Add(outside, Translation(0, 0, 0.07));  // 2
  caster.Add(geometry::MakeBox({0.05, 0.05, 0.05}), Translation(0.11, 0.0, 0.025));  // 3
  caster.Commit();
  const geometry::RenderedView view = geometry::RenderView(caster, camera, X_CK);
  core::Rng rng(3);
  const core::DepthImage depth =
      simulation::ApplyDepthNoise(view, camera, simulation::DepthNoiseParams{}, rng);
  const Segmentation seg = SegmentScene(depth, camera, X_CK);
  const double inner = BestIoU(view, depth, seg, 1);
  EXPECT_GE(inner, 0.65) << "the inside";
  EXPECT_GE(BestIoU(view, depth, seg, 3), 0.8) << "the box";
  SegmentationParams lccp_like;
  lccp_like.convex.smooth_concave = false;
  const Segmentation cut = SegmentScene(depth, camera, X_CK, lccp_like);
  EXPECT_LT(BestIoU(view, depth, cut, 1), inner - 0.1) << "pure convexity keeps less of it";
}

// Two boxes face to face on the table, their tops flush, the second set back 15 mm: depth sees a
// crease where the first's side meets the second's front, and nothing along their tops; the grey
// image (one dark, one light) continues the crease. Without it they are one segment; with it they
// are cut along the edge, and say so. Flush all along (no crease to continue) the edge alone does
// not cut: a print on a box does not part it.
struct FaceToFace {
  core::CameraIntrinsics camera = core::CameraIntrinsics::Preset("640x480");
  core::Pose X_CK = LookAt({0.05, -0.4, 0.5});
  geometry::RenderedView view;
  core::GrayImage gray;
  explicit FaceToFace(double set_back) {
    geometry::Raycaster caster;
    caster.Add(geometry::MakeBox({2.0, 2.0, 0.02}), Translation(0, 0, -0.01));
    caster.Add(geometry::MakeBox({0.08, 0.08, 0.06}), Translation(-0.04, 0, 0.03));          // 1
    caster.Add(geometry::MakeBox({0.08, 0.08, 0.06}), Translation(0.04, set_back, 0.03));    // 2
    caster.Commit();
    view = geometry::RenderView(caster, camera, X_CK);
    gray = core::GrayImage(camera.width, camera.height, 128);
    for (size_t i = 0; i < gray.data.size(); ++i)
      gray.data[i] = view.labels.data[i] == 1 ? 40 : view.labels.data[i] == 2 ? 220 : 128;
  }
};

TEST(ConvexSegments, AGreyEdgeContinuingACreaseCutsBoxesThatDepthCannotPart) {
  const FaceToFace s(0.015);
  const Segmentation depth_only = SegmentScene(s.view.depth, s.camera, s.X_CK);
  EXPECT_LT(BestIoU(s.view, s.view.depth, depth_only, 1), 0.6) << "depth alone parts them";
  SegmentationParams cuts;
  cuts.convex.image_cuts.enabled = true;
  const Segmentation seg = SegmentScene(s.view.depth, s.camera, s.X_CK, cuts, &s.gray);
  for (int box = 1; box <= 2; ++box) {
    EXPECT_GE(BestIoU(s.view, s.view.depth, seg, box), 0.8) << "box " << box;
    const int k = SegmentOf(s.view, seg, box);
    ASSERT_GE(k, 0);
    EXPECT_TRUE(seg.segments[static_cast<size_t>(k)].image_cut) << "box " << box;
  }
  const Segmentation off = SegmentScene(s.view.depth, s.camera, s.X_CK, {}, &s.gray);
  EXPECT_LT(BestIoU(s.view, s.view.depth, off, 1), 0.6) << "cuts off (the default)";
  // A grey image of another size is not used (no cut, no failure).
  const core::GrayImage small(320, 240, 0);
  const Segmentation other = SegmentScene(s.view.depth, s.camera, s.X_CK, cuts, &small);
  EXPECT_EQ(other.segments.size(), depth_only.segments.size());
}

TEST(ConvexSegments, AGreyEdgeWithNoCreaseToContinueCutsNothing) {
  const FaceToFace s(0.0);
  SegmentationParams cuts;
  cuts.convex.image_cuts.enabled = true;
  const Segmentation seg = SegmentScene(s.view.depth, s.camera, s.X_CK, cuts, &s.gray);
  EXPECT_LT(BestIoU(s.view, s.view.depth, seg, 1), 0.6);
  for (const Segment& g : seg.segments) EXPECT_FALSE(g.image_cut);
}

// Bad input: most pixels missing (nine in ten dropped at random): a defined result, the plane
// found. A plane seen edge-on (the camera level with the table): the plane and nothing on it. A
// wall with a box before it and no floor in view (the inside of a bin, seen from above, is such a
// scene): no support plane, and the segmentation runs all the same and says so; the box is a
// segment of its own.
TEST(ConvexSegments, MostPixelsMissingAPlaneSeenEdgeOnAndNoSupportInView) {
  const StackScene s;
  core::DepthImage sparse = s.view.depth;
  core::Rng rng(11);
  for (float& z : sparse.data)
    if (rng.Uniform() < 0.9) z = 0;
  const Segmentation seg = SegmentScene(sparse, s.camera, s.X_CK);
  ASSERT_TRUE(seg.belt_found) << seg.reason;
  for (const Segment& g : seg.segments) EXPECT_GT(g.pixels, 0);
  const core::Pose level = LookAt({0.0, -0.8, 0.002});
  geometry::Raycaster table;
  table.Add(geometry::MakeBox({2.0, 2.0, 0.02}), Translation(0, 0, -0.01));
  table.Commit();
  const Segmentation edge_on =
      SegmentScene(geometry::RenderView(table, s.camera, level).depth, s.camera, level);
  EXPECT_TRUE(edge_on.segments.empty());  // the plane, and nothing on it
  EXPECT_EQ(edge_on.reason, "nothing on the belt");
  // The wall at y = 0.5, a box 10 cm before it; the camera 0.6 m away, looking along +y.
  core::Pose X_CK = core::Pose::Identity();
  X_CK.linear() << 1, 0, 0, 0, 0, 1, 0, -1, 0;  // x right, y down = -z, z forward = +y
  X_CK.translation() = Eigen::Vector3d(0, -0.1, 0);
  geometry::Raycaster bin;
  bin.Add(geometry::MakeBox({2.0, 0.02, 2.0}), Translation(0, 0.51, 0));     // 0: the wall
  bin.Add(geometry::MakeBox({0.08, 0.08, 0.08}), Translation(0, 0.36, 0));  // 1: the box
  bin.Commit();
  const geometry::RenderedView view = geometry::RenderView(bin, s.camera, X_CK);
  const Segmentation no_plane = SegmentScene(view.depth, s.camera, X_CK);
  EXPECT_FALSE(no_plane.belt_found);
  EXPECT_NE(no_plane.reason.find("without a support plane"), std::string::npos)
      << no_plane.reason;
  EXPECT_GE(BestIoU(view, view.depth, no_plane, 1), 0.8);
  for (const Segment& g : no_plane.segments) {
    EXPECT_FALSE(g.support.on_plane);
    EXPECT_TRUE(g.support.rests_on.empty());
  }
  SegmentationParams strict;
  strict.without_support = false;
  EXPECT_TRUE(SegmentScene(view.depth, s.camera, X_CK, strict).segments.empty());
}

}  // namespace
}  // namespace stablegrasp::perception
