#include "core/polygon2d.h"

#include <gtest/gtest.h>

#include "core/random.h"
#include "tests/grasp/reference.h"

namespace stablegrasp::core {
namespace {

TEST(Ssm, SquareAndOutsideAndDegenerate) {
  const std::vector<Eigen::Vector2d> square = {{1, 1}, {-1, 1}, {-1, -1}, {1, -1}};
  EXPECT_DOUBLE_EQ(StaticStabilityMargin(square, {0, 0}), 1.0);
  EXPECT_DOUBLE_EQ(StaticStabilityMargin(square, {0.5, 0}), 0.5);
  EXPECT_DOUBLE_EQ(StaticStabilityMargin(square, {3, 0}), -2.0);  // outside: minus the distance
  EXPECT_NEAR(StaticStabilityMargin(square, {2, 2}), -std::sqrt(2.0),
              1e-15);  // nearest is a corner
  const std::vector<Eigen::Vector2d> line = {{-1, 0}, {0, 0}, {1, 0}};
  EXPECT_DOUBLE_EQ(StaticStabilityMargin(line, {0, 0.5}), -0.5);  // collinear: no inside
  EXPECT_DOUBLE_EQ(StaticStabilityMargin(line, {0, 0}), 0.0);
  // A point inside the hull of the others is not a vertex of the support polygon.
  const std::vector<Eigen::Vector2d> with_inner = {{1, 1}, {-1, 1}, {0.1, 0.1}, {-1, -1}, {1, -1}};
  EXPECT_DOUBLE_EQ(StaticStabilityMargin(with_inner, {0, 0}), 1.0);
}

TEST(Ssm, MatchesBruteForceOnRandomPolygons) {
  Rng rng(42);
  for (int trial = 0; trial < 2000; ++trial) {
    const int n = 3 + trial % 3;
    std::vector<Eigen::Vector2d> p;
    for (int i = 0; i < n; ++i) p.emplace_back(rng.Uniform(-1, 1), rng.Uniform(-1, 1));
    const Eigen::Vector2d h(rng.Uniform(-0.5, 0.5), rng.Uniform(-0.5, 0.5));
    EXPECT_NEAR(StaticStabilityMargin(p, h), testing::ReferenceSsm(p, h), 1e-12)
        << "trial " << trial;
  }
}

}  // namespace
}  // namespace stablegrasp::core
