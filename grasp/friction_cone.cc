#include "grasp/friction_cone.h"

#include <cmath>
#include <numbers>

namespace stablegrasp::grasp {

Eigen::Vector3d TangentOf(const Eigen::Vector3d& n) {
  const Eigen::Vector3d seed =
      std::abs(n.x()) < 0.6 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  return (seed - seed.dot(n) * n).normalized();
}

Eigen::Matrix3Xd FrictionConeEdges(const Eigen::Vector3d& outward_normal, double mu, int edges) {
  const Eigen::Vector3d n = outward_normal.normalized();
  const Eigen::Vector3d t1 = TangentOf(n);
  const Eigen::Vector3d t2 = n.cross(t1);
  const double scale = 1.0 / std::sqrt(1.0 + mu * mu);
  Eigen::Matrix3Xd cone(3, edges);
  for (int j = 0; j < edges; ++j) {
    const double a = 2.0 * std::numbers::pi * j / edges;
    cone.col(j) = scale * (-n + mu * (std::cos(a) * t1 + std::sin(a) * t2));
  }
  return cone;
}

namespace {

/// The primitive wrenches with contact i's friction mu_of(i).
template <typename MuOf>
Wrenches Primitive(const core::Points3& positions, const core::Points3& outward_normals,
                   const Eigen::Vector3d& com, MuOf mu_of, int edges, double torque_scale) {
  const auto n = positions.cols();
  Wrenches w(6, n * edges);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Matrix3Xd cone = FrictionConeEdges(outward_normals.col(i), mu_of(i), edges);
    const Eigen::Vector3d r = torque_scale * (positions.col(i) - com);
    for (int j = 0; j < edges; ++j) {
      w.block<3, 1>(0, i * edges + j) = cone.col(j);
      w.block<3, 1>(3, i * edges + j) = r.cross(cone.col(j));
    }
  }
  return w;
}

}  // namespace

Wrenches PrimitiveWrenches(const core::Points3& positions, const core::Points3& outward_normals,
                           const Eigen::Vector3d& com, double mu, int edges, double torque_scale) {
  return Primitive(positions, outward_normals, com, [mu](Eigen::Index) { return mu; }, edges,
                   torque_scale);
}

Wrenches PrimitiveWrenches(const core::Points3& positions, const core::Points3& outward_normals,
                           const Eigen::Vector3d& com, const std::vector<double>& mu, int edges,
                           double torque_scale) {
  return Primitive(positions, outward_normals, com,
                   [&mu](Eigen::Index i) { return mu[static_cast<size_t>(i)]; }, edges,
                   torque_scale);
}

}  // namespace stablegrasp::grasp
