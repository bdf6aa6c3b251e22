// Fingertip accessibility against analytic expectations: a box on a belt with a neighbour close to
// one side, an L bracket's inside corner, and the approach-path test between two fingers.

#include "grasp/accessibility.h"
#include "grasp/landing.h"

#include <gtest/gtest.h>

#include <iostream>

#include "simulation/products.h"
#include "geometry/surface_nodes.h"
#include "geometry/primitives.h"

namespace stablegrasp::grasp {
namespace {

core::Pose At(double x, double y, double z) {
  core::Pose X = core::Pose::Identity();
  X.translation() = Eigen::Vector3d(x, y, z);
  return X;
}

core::SurfaceNodes Posed(const core::SurfaceNodes& nodes, const core::Pose& X) {
  core::SurfaceNodes out = nodes;
  out.positions = X * nodes.positions;
  out.normals = X.linear() * nodes.normals;
  return out;
}

/// The belt (top at z = 0, in access.belt_geometries) and an s-sized cube standing on it at the
/// origin; returns the cube's geometry id.
int AddBeltAndCube(geometry::Raycaster& scene, AccessScene& access, double s) {
  access.belt_geometries.push_back(
      scene.Add(geometry::MakeBox({1.0, 1.0, 0.01}), At(0, 0, -0.005)));
  return scene.Add(geometry::MakeBox({s, s, s}), At(0, 0, s / 2));
}

// The fine sweep of grasp::LandFingertips is the reference: a fingertip that accessibility lets in
// must arrive at its contact, touching its own object first (all but a few that slip between the
// rays). A cube with neighbours touching it: a cylinder against its +x face (a crevice on each
// side of the line of contact), a lower box against its -y face.
TEST(Accessibility, ReachableNodesLandOnTheirObjectFirst) {
  const double s = 0.04;
  geometry::Raycaster scene;
  AccessScene access{&scene, {}, 0.0};
  const int object = AddBeltAndCube(scene, access, s);
  scene.Add(geometry::MakeCylinder(0.015, 0.05, 96), At(s / 2 + 0.015, 0.004, 0.025));
  scene.Add(geometry::MakeBox({0.03, 0.02, 0.02}), At(0.01, -s / 2 - 0.01, 0.01));
  scene.Commit();
  geometry::NodeParams np;
  np.spacing = 0.002;
  const core::SurfaceNodes nodes =
      Posed(geometry::SampleSurfaceNodes(geometry::MakeBox({s, s, s}), np), At(0, 0, s / 2));
  const Accessibility a = ComputeAccessibility(access, object, nodes);
  const std::vector<int> reachable = a.ReachableNodes();
  ASSERT_GT(reachable.size(), 500u);
  core::SurfaceNodes chosen;
  chosen.positions = nodes.positions(Eigen::all, reachable);
  chosen.normals = nodes.normals(Eigen::all, reachable);
  const auto landed = LandFingertips(access, chosen, a.approach(Eigen::all, reachable));
  int wrong = 0;
  for (size_t k = 0; k < landed.size(); ++k) {
    const bool ok = landed[k].outcome == Landing::kTouched && landed[k].geometry == object &&
                    std::abs(landed[k].shortfall) < 1e-4;
    if (!ok && ++wrong <= 3)
      std::cout << "node " << chosen.positions.col(static_cast<Eigen::Index>(k)).transpose()
                    << " normal " << chosen.normals.col(static_cast<Eigen::Index>(k)).transpose()
                    << ": " << ToString(landed[k].outcome) << " geometry " << landed[k].geometry
                    << " shortfall " << landed[k].shortfall << "\n";
  }
  // The rays sample: a box edge running along the approach can pass between them (2 of 820 nodes
  // here; 4 without the rays from the fingertip's centre). The planner's chosen contacts are
  // checked by the sweep itself.
  EXPECT_LE(wrong, 3) << "of " << landed.size();
}

// A 40 mm cube on the belt (z = 0) and a second cube 6 mm away on its +x side: closer than a
// fingertip (8 mm) is wide.
TEST(Accessibility, BoxOnTheBeltWithANeighbourMatchesTheGeometry) {
  const double s = 0.04, gap = 0.006;
  geometry::Raycaster scene;
  AccessScene access{&scene, {}, 0.0};
  const int object = AddBeltAndCube(scene, access, s);
  scene.Add(geometry::MakeBox({s, s, s}), At(s + gap, 0, s / 2));
  scene.Commit();
  geometry::NodeParams np;
  np.spacing = 0.003;
  const core::SurfaceNodes nodes =
      Posed(geometry::SampleSurfaceNodes(geometry::MakeBox({s, s, s}), np), At(0, 0, s / 2));
  FingertipParams fp;
  fp.max_tilt_deg = 0;  // straight along the normals: the analytic classes below
  const Accessibility a = ComputeAccessibility(access, object, nodes, fp);
  ASSERT_EQ(a.access.size(), static_cast<size_t>(nodes.positions.cols()));
  int checked = 0;
  for (Eigen::Index i = 0; i < nodes.positions.cols(); ++i) {
    const Eigen::Vector3d p = nodes.positions.col(i), n = nodes.normals.col(i);
    Access expected = Access::kReachable;
    if ((p + fp.radius * n).z() < fp.radius + fp.belt_clearance)
      expected = Access::kTooCloseToBelt;
    else if (n.x() > 0.9)
      expected = Access::kBlockedByNeighbour;
    EXPECT_EQ(ToString(a.access[static_cast<size_t>(i)]), ToString(expected))
        << p.transpose() << " / " << n.transpose();
    ++checked;
  }
  EXPECT_GT(checked, 500);
  // Cast on several threads: the same answer.
  FingertipParams four = fp;
  four.threads = 4;
  EXPECT_EQ(ComputeAccessibility(access, object, nodes, four).access, a.access);
  EXPECT_GT(a.counts[static_cast<size_t>(Access::kReachable)], 0);
  EXPECT_GT(a.counts[static_cast<size_t>(Access::kBlockedByNeighbour)], 0);
  int sum = 0;
  for (int c : a.counts) sum += c;
  EXPECT_EQ(sum, nodes.positions.cols());
}

// An L bracket lying flat: nodes on an inside face within a fingertip radius of the inside
// corner are blocked by the bracket itself; the middle of the top is reachable.
TEST(Accessibility, InsideCornerOfABracketIsBlockedBySelf) {
  geometry::Raycaster scene;
  AccessScene access{&scene, {}, 0.0};
  access.belt_geometries.push_back(
      scene.Add(geometry::MakeBox({1.0, 1.0, 0.01}), At(0, 0, -0.005)));
  const core::TriangleMesh bracket = simulation::MakeBracket(false);  // arms 40 mm, 8 mm thick
  const int object = scene.Add(bracket, core::Pose::Identity());
  scene.Commit();
  core::SurfaceNodes nodes;
  nodes.positions.resize(3, 3);
  nodes.normals.resize(3, 3);
  // Inside face of the horizontal arm (y = 8 mm, normal +y), 2 mm from the inside corner at x = 8.
  nodes.positions.col(0) = Eigen::Vector3d(0.010, 0.008, 0.010);
  nodes.normals.col(0) = Eigen::Vector3d::UnitY();
  // The same face 20 mm from the corner: free.
  nodes.positions.col(1) = Eigen::Vector3d(0.030, 0.008, 0.010);
  nodes.normals.col(1) = Eigen::Vector3d::UnitY();
  // The top of the horizontal arm.
  nodes.positions.col(2) = Eigen::Vector3d(0.030, 0.004, 0.020);
  nodes.normals.col(2) = Eigen::Vector3d::UnitZ();
  const Accessibility a = ComputeAccessibility(access, object, nodes);
  EXPECT_EQ(ToString(a.access[0]), "blocked_by_self");
  EXPECT_EQ(ToString(a.access[1]), "reachable");
  EXPECT_EQ(ToString(a.access[2]), "reachable");
  EXPECT_EQ(a.ReachableNodes(), (std::vector<int>{1, 2}));
}

// A fingertip that would start inside a tall neighbour is blocked even though the neighbour's far
// side is beyond the approach distance; the normal of a ray's exit hit faces along the ray.
TEST(Accessibility, StartingInsideATallNeighbourIsBlocked) {
  const double s = 0.04;
  geometry::Raycaster scene;
  AccessScene access{&scene, {}, 0.0};
  const int object = scene.Add(geometry::MakeBox({s, s, s}), At(0, 0, s / 2));
  // 2 mm beyond the +x face, 100 mm tall: closer than a fingertip radius to the top's edge.
  scene.Add(geometry::MakeBox({0.1, s, 0.1}), At(s / 2 + 0.002 + 0.05, 0, 0.05));
  scene.Commit();
  core::SurfaceNodes nodes;
  nodes.positions.resize(3, 2);
  nodes.normals.resize(3, 2);
  nodes.positions.col(0) = Eigen::Vector3d(s / 2 - 0.001, 0, s);  // top, 1 mm from the edge
  nodes.normals.col(0) = Eigen::Vector3d::UnitZ();
  nodes.positions.col(1) = Eigen::Vector3d(-s / 4, 0, s);  // top, far from it
  nodes.normals.col(1) = Eigen::Vector3d::UnitZ();
  const Accessibility a = ComputeAccessibility(access, object, nodes);
  EXPECT_EQ(ToString(a.access[0]), "blocked_by_neighbour");
  EXPECT_EQ(ToString(a.access[1]), "reachable");
  // The convention the test relies on.
  Eigen::Matrix3Xf o(3, 1), d(3, 1);
  o.col(0) = Eigen::Vector3f(0, 0, 0.02f);
  d.col(0) = Eigen::Vector3f(0, 0, 1);
  std::vector<geometry::RayHit> hits;
  scene.Cast(o, d, hits);
  ASSERT_EQ(hits[0].geometry, object);
  EXPECT_GT(hits[0].normal.dot(d.col(0)), 0.99f);
}

// Next to a neighbour 12 mm away (the fingertip fits, its straight path does not), a side node
// near the top is reached from above (the approach tilted up), one low on the side is not.
TEST(Accessibility, BlockedNodesAreTriedWithTheApproachTiltedUp) {
  const double s = 0.04;
  geometry::Raycaster scene;
  AccessScene access{&scene, {}, 0.0};
  const int object = AddBeltAndCube(scene, access, s);
  scene.Add(geometry::MakeBox({s, s, s}), At(s + 0.012, 0, s / 2));
  scene.Commit();
  core::SurfaceNodes nodes;
  nodes.positions.resize(3, 2);
  nodes.normals.resize(3, 2);
  nodes.positions.col(0) = Eigen::Vector3d(s / 2, 0, 0.038);
  nodes.positions.col(1) = Eigen::Vector3d(s / 2, 0, 0.012);
  nodes.normals.colwise() = Eigen::Vector3d::UnitX();
  const Accessibility a = ComputeAccessibility(access, object, nodes);
  EXPECT_EQ(ToString(a.access[0]), "reachable");
  EXPECT_NEAR(a.approach.col(0).norm(), 1.0, 1e-12);
  EXPECT_GT(a.approach(2, 0), 0.4);                     // tilted up ...
  EXPECT_GE(a.approach.col(0).dot(nodes.normals.col(0)), 0.5 - 1e-9);  // ... at most 60 degrees
  EXPECT_EQ(ToString(a.access[1]), "blocked_by_neighbour");
  FingertipParams straight;
  straight.max_tilt_deg = 0;
  EXPECT_EQ(ToString(ComputeAccessibility(access, object, nodes, straight).access[0]),
            "blocked_by_neighbour");
}

TEST(Accessibility, ApproachPathsOfTwoFingersMustNotCross) {
  const FingertipParams fp;  // radius 4 mm
  // Opposite sides of a 40 mm part: clear.
  EXPECT_TRUE(ApproachPathsClear({0.02, 0, 0}, {1, 0, 0}, {-0.02, 0, 0}, {-1, 0, 0}, fp));
  // Side by side, 5 mm apart, same direction: the fingertips overlap.
  EXPECT_FALSE(ApproachPathsClear({0.02, 0, 0}, {1, 0, 0}, {0.02, 0.005, 0}, {1, 0, 0}, fp));
  // 10 mm apart, same direction: clear.
  EXPECT_TRUE(ApproachPathsClear({0.02, 0, 0}, {1, 0, 0}, {0.02, 0.010, 0}, {1, 0, 0}, fp));
  // Converging paths that cross further out.
  EXPECT_FALSE(ApproachPathsClear({0.0, 0, 0}, Eigen::Vector3d(1, 1, 0).normalized(),
                                  {0.02, 0, 0}, Eigen::Vector3d(-1, 1, 0).normalized(), fp));
}

}  // namespace
}  // namespace stablegrasp::grasp
