#include "geometry/surface_nodes.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/random.h"
#include "simulation/products.h"
#include "geometry/primitives.h"

namespace stablegrasp::geometry {
using namespace stablegrasp::simulation;  // NOLINT (the products sampled)

namespace {

TEST(SurfaceNodes, ResampledNodesArePoissonDiskOnTheSphereWithRadialNormals) {
  const double r = 0.02, spacing = 0.002;
  const core::TriangleMesh sphere = MakeIcosphere(r, 4);
  NodeParams p;
  p.spacing = spacing;
  const core::SurfaceNodes nodes = SampleSurfaceNodes(sphere, p);
  ASSERT_GT(nodes.size(), 100);
  double min_dist = 1e9;
  for (int i = 0; i < nodes.size(); ++i) {
    const Eigen::Vector3d x = nodes.positions.col(i);
    EXPECT_NEAR(x.norm(), r, 0.002 * r);                        // on the surface
    EXPECT_GT(nodes.normals.col(i).dot(x.normalized()), 0.99);  // outward
    for (int j = i + 1; j < nodes.size(); ++j)
      min_dist = std::min(min_dist, (nodes.positions.col(j) - x).norm());
  }
  EXPECT_GE(min_dist, spacing);
  // Coverage: random surface points are never far from a node.
  core::Rng rng(5);
  for (int k = 0; k < 200; ++k) {
    const Eigen::Vector3d q =
        r * Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal()).normalized();
    EXPECT_LT((nodes.positions.colwise() - q).colwise().norm().minCoeff(), 2 * spacing);
  }
}

TEST(SurfaceNodes, SameSeedSameNodes) {
  const core::TriangleMesh m = MakeBuiltinProduct("closure");
  NodeParams p;
  p.seed = 3;
  const auto a = SampleSurfaceNodes(m, p), b = SampleSurfaceNodes(m, p);
  ASSERT_EQ(a.positions.cols(), b.positions.cols());
  EXPECT_TRUE(a.positions == b.positions);
  p.seed = 4;
  // Another seed may give another count (Eigen asserts on comparing matrices of two sizes).
  const auto c = SampleSurfaceNodes(m, p);
  EXPECT_TRUE(c.positions.cols() != a.positions.cols() || !c.positions.isApprox(a.positions));
}

TEST(SurfaceNodes, VertexModeUsesTheVerticesWithAveragedNormals) {
  const core::TriangleMesh sphere = MakeIcosphere(1.0, 2);
  NodeParams p;
  p.mode = NodeMode::kVertices;
  const auto nodes = SampleSurfaceNodes(sphere, p);
  ASSERT_EQ(nodes.size(), sphere.vertices.cols());
  for (int i = 0; i < nodes.size(); ++i)
    EXPECT_GT(nodes.normals.col(i).dot(nodes.positions.col(i)), 0.99);
}

TEST(SurfaceNodes, RejectsBadSpacing) {
  const core::TriangleMesh m = MakeBox({1, 1, 1});
  NodeParams p;
  p.spacing = 0;
  EXPECT_THROW(SampleSurfaceNodes(m, p), core::InputError);
  p.spacing = 1e-5;  // 6 m^2 at 10 um: billions of nodes
  EXPECT_THROW(SampleSurfaceNodes(m, p), core::InputError);
}

}  // namespace
}  // namespace stablegrasp::geometry
