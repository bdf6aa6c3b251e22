#pragma once
/// @file Linearised friction cones and primitive contact wrenches.

#include <vector>

#include "core/types.h"

namespace stablegrasp::grasp {

using Wrenches = Eigen::Matrix<double, 6, Eigen::Dynamic>;

/// A unit tangent orthogonal to `n`, chosen deterministically (the same `n` gives the same one).
Eigen::Vector3d TangentOf(const Eigen::Vector3d& n);

/// `edges` unit force directions on the boundary of the friction cone at a contact with outward
/// unit normal `outward_normal`: the inward normal tilted by atan(mu), evenly spaced around it.
Eigen::Matrix3Xd FrictionConeEdges(const Eigen::Vector3d& outward_normal, double mu, int edges);

/// The primitive wrenches [f; torque_scale * (p - com) x f] of every cone edge f of every contact,
/// contact-major: 6 x (contacts * edges).
Wrenches PrimitiveWrenches(const core::Points3& positions, const core::Points3& outward_normals,
                           const Eigen::Vector3d& center_of_mass, double mu, int edges,
                           double torque_scale);
/// The same with each contact's own friction coefficient (`mu[i]` for contact i).
Wrenches PrimitiveWrenches(const core::Points3& positions, const core::Points3& outward_normals,
                           const Eigen::Vector3d& center_of_mass, const std::vector<double>& mu,
                           int edges, double torque_scale);

}  // namespace stablegrasp::grasp
