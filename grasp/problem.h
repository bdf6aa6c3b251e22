#pragma once
/// @file The grasp-planning problem: surface nodes, centre of mass, gravity, friction, hand.

#include <vector>

#include "core/types.h"

namespace stablegrasp::grasp {

/// What a real hand imposes on a set of contacts.
struct HandLimits {
  double max_span{0.20};      ///< m, largest allowed distance between two fingertips.
  double min_spacing{0.005};  ///< m, smallest allowed distance between two fingertips.
  /// m; when > 0, the fingertips are spheres of this radius coming in along the nodes' normals
  /// over approach_distance, and no two of those capsules may meet (ApproachPathsClear).
  double fingertip_radius{0};
  double approach_distance{0};  ///< m.
};

/// Choose `fingers` of the nodes as fingertip contacts.
struct GraspProblem {
  core::SurfaceNodes nodes;                                 ///< m, outward unit normals.
  /// Per node, the unit direction of the fingertip's free path (see grasp::Accessibility);
  /// empty means along the normals. Used with HandLimits::fingertip_radius.
  core::Points3 approach;
  Eigen::Vector3d center_of_mass{Eigen::Vector3d::Zero()};  ///< m, same frame as the nodes.
  Eigen::Vector3d gravity{0, 0, -1};  ///< Direction of gravity (normalised on use).
  double mu{0.5};                     ///< Coulomb friction coefficient, > 0.
  /// Per node, the friction its cone keeps (a fragile footprint keeps less: grasp::Footprint);
  /// empty means mu at every node. Each in (0, mu].
  std::vector<double> node_mu;
  int fingers{3};                     ///< 3, 4 or 5.
  int cone_edges{8};                  ///< Edges of the linearised cones, >= 3.
  HandLimits hand;
  /// 1/m, scales torques in the wrench space; 0 means 1 / (largest node distance from the centre
  /// of mass), which makes forces and torques commensurate.
  double torque_scale{0};
  double mass{0};  ///< kg, for finger forces; 0 means unknown (forces are not computed).
};

/// @throws core::InputError with the offending value for fingers outside 3..5, mu <= 0 or not
///         finite, fewer than 3 cone edges, fewer nodes than fingers, non-finite nodes, a zero
///         gravity vector, or negative hand limits.
void ValidateProblem(const GraspProblem& problem);

/// The torque scale the problem asks for (resolving 0 to the default).
double ResolveTorqueScale(const GraspProblem& problem);

}  // namespace stablegrasp::grasp
