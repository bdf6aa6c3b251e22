#pragma once
/// @file The smallest fingertip normal forces that hold the object's weight (GLPK).

#include <string>
#include <vector>

#include "core/types.h"

namespace stablegrasp::grasp {

struct FingerForces {
  bool feasible{false};
  std::vector<double> normal_forces;    ///< N, per contact, along the inward normal.
  std::vector<Eigen::Vector3d> forces;  ///< N, total contact force per contact.
  double max_normal_force{0};           ///< N.
  std::string reason;                   ///< Why no forces hold the weight, empty otherwise.
};

/// Minimises the largest normal force (then, slightly, their sum) over forces in the linearised
/// friction cones that balance the weight `mass * g` along `gravity` with zero net torque about the
/// centre of mass. Linear programme solved by GLPK's simplex.
FingerForces SolveFingerForces(const core::Points3& positions, const core::Points3& outward_normals,
                               const Eigen::Vector3d& center_of_mass,
                               const Eigen::Vector3d& gravity, double mu, int edges, double mass,
                               double g = 9.80665);

}  // namespace stablegrasp::grasp
