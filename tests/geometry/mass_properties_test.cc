#include "geometry/mass_properties.h"

#include <gtest/gtest.h>

#include <numbers>

#include "core/error.h"
#include "geometry/mesh_topology.h"
#include "simulation/products.h"
#include "geometry/primitives.h"

namespace stablegrasp::geometry {
using namespace stablegrasp::simulation;  // NOLINT (the products measured)

namespace {

TEST(MassProperties, BoxMatchesAnalyticInertiaUnderRigidMotion) {
  const double a = 0.04, b = 0.03, c = 0.02;
  core::TriangleMesh box = MakeBox({a, b, c});
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Vector3d t(0.5, -2.0, 3.0);
  box.vertices = (R * box.vertices).colwise() + t;
  const MassProperties mp = ComputeMassProperties(box);
  EXPECT_NEAR(mp.volume, a * b * c, 1e-15);
  EXPECT_NEAR((mp.center_of_mass - t).norm(), 0, 1e-12);
  const double v = a * b * c;
  const Eigen::Matrix3d expected =
      R *
      Eigen::Vector3d(v * (b * b + c * c) / 12, v * (a * a + c * c) / 12, v * (a * a + b * b) / 12)
          .asDiagonal() *
      R.transpose();
  EXPECT_LT((mp.unit_inertia - expected).norm(), 1e-12 * expected.norm() + 1e-18);
  EXPECT_NEAR(mp.surface_area, 2 * (a * b + b * c + a * c), 1e-15);
}

TEST(MassProperties, CylinderVolumeIsThePrismVolume) {
  const int n = 48;
  const double r = 0.02, h = 0.05;
  const MassProperties mp = ComputeMassProperties(MakeCylinder(r, h, n));
  EXPECT_NEAR(mp.volume, 0.5 * n * r * r * std::sin(2 * std::numbers::pi / n) * h, 1e-15);
  EXPECT_NEAR(mp.center_of_mass.z(), h / 2, 1e-12);
  EXPECT_NEAR(mp.center_of_mass.head<2>().norm(), 0, 1e-12);
}

TEST(MassProperties, InsideOutMeshIsReoriented) {
  core::TriangleMesh box = MakeBox({1, 1, 1});
  box.faces.row(1).swap(box.faces.row(2));
  EXPECT_LT(ComputeMassProperties(box).volume, 0);
  EXPECT_NEAR(ComputeMassProperties(OrientOutward(box)).volume, 1.0, 1e-12);
}

TEST(MeshTopology, DetectsOpenNonManifoldAndMisoriented) {
  const core::TriangleMesh box = MakeBox({1, 1, 1});
  EXPECT_TRUE(CheckTopology(box).closed());
  EXPECT_TRUE(CheckTopology(box).oriented());
  EXPECT_EQ(CheckTopology(box).Describe(), "closed, manifold, oriented");

  core::TriangleMesh open = box;
  open.faces.conservativeResize(3, 10);  // drop one square side
  const MeshTopology t = CheckTopology(open);
  EXPECT_EQ(t.boundary_edges, 4);
  EXPECT_FALSE(t.closed());
  EXPECT_NE(t.Describe().find("open"), std::string::npos);

  core::TriangleMesh fin = box;
  fin.vertices.conservativeResize(3, 9);
  fin.vertices.col(8) = Eigen::Vector3d(0, 0, 5);
  fin.faces.conservativeResize(3, 13);
  fin.faces.col(12) =
      Eigen::Vector3i(fin.faces(0, 0), fin.faces(1, 0), 8);  // third face on an edge
  EXPECT_GT(CheckTopology(fin).nonmanifold_edges, 0);

  core::TriangleMesh flipped = box;
  std::swap(flipped.faces(1, 0), flipped.faces(2, 0));
  EXPECT_GT(CheckTopology(flipped).misoriented_edges, 0);
}

TEST(Products, BuiltinsAreClosedSolids) {
  for (const auto& name : BuiltinProductNames()) {
    SCOPED_TRACE(name);
    const core::TriangleMesh m = MakeBuiltinProduct(name);
    const MeshTopology t = CheckTopology(m);
    EXPECT_TRUE(t.closed() && t.oriented()) << t.Describe();
    EXPECT_GT(ComputeMassProperties(m).volume, 0);
  }
  EXPECT_THROW(MakeBuiltinProduct("teapot"), core::InputError);
}

}  // namespace
}  // namespace stablegrasp::geometry
