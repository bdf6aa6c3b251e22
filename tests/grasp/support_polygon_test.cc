#include "grasp/support_polygon.h"

#include <gtest/gtest.h>

namespace stablegrasp::grasp {
namespace {

TEST(PlaneProjection, IsOrthonormalAndOrthogonalToGravity) {
  for (const Eigen::Vector3d& g :
       {Eigen::Vector3d(0, 0, -1), Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0.3, -2, 1)}) {
    const auto pp = PlaneProjection::OrthogonalTo(g);
    EXPECT_NEAR(pp.u.dot(g), 0, 1e-12);
    EXPECT_NEAR(pp.v.dot(g), 0, 1e-12);
    EXPECT_NEAR(pp.u.norm(), 1, 1e-12);
    EXPECT_NEAR(pp.u.cross(pp.v).dot(-g.normalized()), 1, 1e-12);  // right-handed top view
  }
}

}  // namespace
}  // namespace stablegrasp::grasp
