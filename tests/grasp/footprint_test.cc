// Fingertip footprints against the geometry: on a cube's faces the patch normal is the face's and
// may turn only by the rotation error; within a few millimetres of an edge it turns by a share of
// the edge's 90 degrees; the friction kept follows. And the planner uses per-node friction: a
// grasp's margin shrinks with cones a tenth as wide, in the search and in the final check.

#include "grasp/footprint.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/error.h"
#include "simulation/products.h"
#include "geometry/surface_nodes.h"
#include "grasp/planner.h"
#include "tests/grasp/fixtures.h"
#include "geometry/primitives.h"

namespace stablegrasp::grasp {
namespace {

TEST(Footprint, FacesAreFirmAndEdgesAreNot) {
  const double s = 0.03;
  geometry::NodeParams np;
  np.spacing = 0.001;
  const core::SurfaceNodes nodes = geometry::SampleSurfaceNodes(geometry::MakeBox({s, s, s}), np);
  const FootprintParams fp;
  const Footprint f = ComputeFootprint(nodes, fp);
  ASSERT_EQ(f.turn_deg.size(), static_cast<size_t>(nodes.size()));
  int faces = 0, edges = 0;
  for (int i = 0; i < nodes.size(); ++i) {
    const Eigen::Vector3d p = nodes.positions.col(i);
    // Distance to the nearest edge of the face the node is on: the two smaller of |s/2 - |p_k||
    // over the coordinates other than the face's own.
    std::array<double, 3> gap{};
    for (int k = 0; k < 3; ++k) gap[static_cast<size_t>(k)] = s / 2 - std::abs(p(k));
    std::sort(gap.begin(), gap.end());
    const double to_edge = gap[1];  // gap[0] ~ 0 is the face itself
    if (to_edge > fp.patch_radius + fp.window + 1e-4) {
      ++faces;
      EXPECT_NEAR(f.turn_deg[static_cast<size_t>(i)], fp.rotation_error_deg, 1e-6);
      EXPECT_GT(f.normals.col(i).dot(nodes.normals.col(i)), std::cos(1e-6));
    } else if (to_edge < 0.5 * fp.patch_radius) {
      ++edges;
      EXPECT_GT(f.turn_deg[static_cast<size_t>(i)], fp.rotation_error_deg + 5.0) << p.transpose();
      EXPECT_LT(f.normals.col(i).dot(nodes.normals.col(i)), std::cos(5 * std::numbers::pi / 180));
    }
  }
  EXPECT_GT(faces, 1000);
  EXPECT_GT(edges, 200);
  const std::vector<double> mu = FootprintFriction(f, 0.4);
  const double face_mu = std::tan(std::atan(0.4) - fp.rotation_error_deg * std::numbers::pi / 180);
  EXPECT_NEAR(*std::max_element(mu.begin(), mu.end()), face_mu, 1e-9);
  EXPECT_GE(*std::min_element(mu.begin(), mu.end()), 0.05 - 1e-12);
}

// The crease check against its geometry. A box is convex: nothing changes. In the inner corner of
// a floor and a wall, the sphere on a floor node x from the wall meets the wall once x < R, so
// within R + margin of it the normal may turn by the corner's 90 degrees; beyond, nothing changes.
TEST(Footprint, CreasesAreMarkedWhereTheSphereNearlyMeetsTheirSecondFace) {
  FootprintParams off, on;
  on.fingertip_radius = 0.004;
  geometry::NodeParams np;
  np.spacing = 0.001;
  const core::SurfaceNodes box =
      geometry::SampleSurfaceNodes(geometry::MakeBox({0.03, 0.03, 0.03}), np);
  EXPECT_EQ(ComputeFootprint(box, on).turn_deg, ComputeFootprint(box, off).turn_deg);
  const std::vector<bool> box_crease = ComputeFootprint(box, on).crease;
  EXPECT_EQ(std::count(box_crease.begin(), box_crease.end(), true), 0);

  const double step = 0.0005;
  std::vector<Eigen::Vector3d> pos, nor;
  for (double y = -0.01; y <= 0.01 + 1e-9; y += step) {
    for (double x = step; x <= 0.03 + 1e-9; x += step) pos.emplace_back(x, y, 0), nor.emplace_back(0, 0, 1);
    for (double z = step; z <= 0.02 + 1e-9; z += step) pos.emplace_back(0, y, z), nor.emplace_back(1, 0, 0);
  }
  core::SurfaceNodes corner;
  corner.positions.resize(3, static_cast<Eigen::Index>(pos.size()));
  corner.normals.resize(3, static_cast<Eigen::Index>(pos.size()));
  for (size_t i = 0; i < pos.size(); ++i)
    corner.positions.col(static_cast<Eigen::Index>(i)) = pos[i],
    corner.normals.col(static_cast<Eigen::Index>(i)) = nor[i];
  const Footprint with = ComputeFootprint(corner, on), without = ComputeFootprint(corner, off);
  const double reach = on.fingertip_radius + on.crease_margin;
  int near = 0, far = 0;
  for (size_t i = 0; i < pos.size(); ++i) {
    if (nor[i].z() < 0.5 || std::abs(pos[i].y()) > 0.005) continue;  // floor nodes, mid-width
    const double x = pos[i].x();
    if (x < reach - step) {
      ++near;
      EXPECT_GT(with.turn_deg[i], 85.0) << x;
      EXPECT_TRUE(with.crease[i]) << x;
      EXPECT_FALSE(without.crease[i]) << x;  // no fingertip radius: no crease check
    } else if (x > reach + step) {
      ++far;
      EXPECT_DOUBLE_EQ(with.turn_deg[i], without.turn_deg[i]) << x;
      EXPECT_FALSE(with.crease[i]) << x;
    }
  }
  EXPECT_GT(near, 100);
  EXPECT_GT(far, 500);
}

TEST(Footprint, RejectsBadParameters) {
  core::SurfaceNodes nodes;
  nodes.positions = Eigen::Matrix3Xd::Zero(3, 1);
  nodes.normals = Eigen::Matrix3Xd::Zero(3, 1);
  nodes.normals(2, 0) = 1;
  FootprintParams bad;
  bad.patch_radius = 0;
  EXPECT_THROW(ComputeFootprint(nodes, bad), core::InputError);
}

TEST(Footprint, PlannerUsesEachNodesFriction) {
  GraspProblem p = testing::CylinderRings(0.02, 24, 3, 0.02, 3);
  p.mu = 0.5;
  const PlanResult full = PlanGrasp(p);
  ASSERT_TRUE(full.force_closure) << full.reason;
  p.node_mu.assign(static_cast<size_t>(p.nodes.size()), 0.05);
  const PlanResult narrow = PlanGrasp(p);
  // The final hull is built with the narrow cones: its margin shrinks with them.
  EXPECT_LT(narrow.hull.epsilon, 0.3 * full.hull.epsilon);
  EXPECT_LT(EvaluateContacts(p, full.best.nodes).hull.epsilon, 0.3 * full.hull.epsilon);
  p.node_mu.assign(2, 0.1);  // not one per node
  EXPECT_THROW(PlanGrasp(p), core::InputError);
  p.node_mu.assign(static_cast<size_t>(p.nodes.size()), 0.6);  // above mu
  EXPECT_THROW(PlanGrasp(p), core::InputError);
}

}  // namespace
}  // namespace stablegrasp::grasp
