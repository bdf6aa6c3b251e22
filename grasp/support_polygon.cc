#include "grasp/support_polygon.h"

#include <cmath>

namespace stablegrasp::grasp {

PlaneProjection PlaneProjection::OrthogonalTo(const Eigen::Vector3d& gravity) {
  const Eigen::Vector3d up = -gravity.normalized();
  // Prefer the x axis as u so that the default gravity (-z) gives the identity top view.
  Eigen::Vector3d seed =
      std::abs(up.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  PlaneProjection p;
  p.u = (seed - seed.dot(up) * up).normalized();
  p.v = up.cross(p.u);
  return p;
}

}  // namespace stablegrasp::grasp
