#pragma once
// Problems with known answers for the grasp tests.

#include <cmath>
#include <numbers>

#include "grasp/problem.h"

namespace stablegrasp::testing {

/// `rings` rings of `per_ring` nodes on the side of a cylinder of radius r around z, centred on
/// the centre of mass at the origin, outward radial normals.
inline grasp::GraspProblem CylinderRings(double r, int per_ring, int rings, double height,
                                         int fingers) {
  grasp::GraspProblem p;
  p.fingers = fingers;
  p.nodes.positions.resize(3, per_ring * rings);
  p.nodes.normals.resize(3, per_ring * rings);
  for (int k = 0; k < rings; ++k)
    for (int j = 0; j < per_ring; ++j) {
      const double a = 2 * std::numbers::pi * j / per_ring;
      const double z = rings == 1 ? 0.0 : height * (k / (rings - 1.0) - 0.5);
      p.nodes.positions.col(k * per_ring + j) =
          Eigen::Vector3d(r * std::cos(a), r * std::sin(a), z);
      p.nodes.normals.col(k * per_ring + j) = Eigen::Vector3d(std::cos(a), std::sin(a), 0);
    }
  return p;
}

/// Contacts given explicitly (positions and outward normals), centre of mass at `com`.
inline grasp::GraspProblem Contacts(const std::vector<Eigen::Vector3d>& pos,
                                    const std::vector<Eigen::Vector3d>& nrm, double mu,
                                    const Eigen::Vector3d& com = Eigen::Vector3d::Zero()) {
  grasp::GraspProblem p;
  p.fingers = static_cast<int>(pos.size());
  p.mu = mu;
  p.center_of_mass = com;
  p.nodes.positions.resize(3, static_cast<Eigen::Index>(pos.size()));
  p.nodes.normals.resize(3, static_cast<Eigen::Index>(pos.size()));
  for (size_t i = 0; i < pos.size(); ++i) {
    p.nodes.positions.col(static_cast<Eigen::Index>(i)) = pos[i];
    p.nodes.normals.col(static_cast<Eigen::Index>(i)) = nrm[i].normalized();
  }
  return p;
}

}  // namespace stablegrasp::testing
