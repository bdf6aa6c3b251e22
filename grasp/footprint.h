#pragma once
/// @file A fingertip's footprint on the surface: what normal it really meets at a node, and how
/// much that normal can turn under the pose's error. A sphere pressed onto an edge, a rib or a
/// corner meets the mean of the faces' normals there, not the one sample's; and a contact a
/// fraction of a millimetre from an edge meets a different mean. The planner keeps its friction
/// cone margin against that turn (GraspProblem::node_mu), so a grasp that holds only with the
/// exact sample normal is not chosen.

#include <vector>

#include "core/types.h"

namespace stablegrasp::grasp {

struct FootprintParams {
  double patch_radius{0.002};     ///< m, radius of the fingertip's contact patch.
  double window{0.002};           ///< m, neighbourhood over which the patch normal's turn is read.
  double position_error{0.0005};  ///< m, expected contact position error (pose, calibration).
  double rotation_error_deg{1.0};  ///< Expected orientation error of the pose.
  /// m, the fingertip sphere's radius for the crease check (0: no check). A sphere pressed into
  /// a concave crease (the inner corner of a bracket, between the spikes of an extrusion) a
  /// fraction of a millimetre from meeting its second face lands on that face under a small pose
  /// error: the normal it meets turns by the angle between the faces.
  double fingertip_radius{0};
  /// m: surface that rises above a node's tangent plane to within this of the fingertip sphere
  /// resting on the node ...
  double crease_margin{0.001};
  /// ... with a normal turned more than this from the node's counts (a gently curved concave
  /// surface holds the sphere where it is).
  double crease_angle_deg{20};
};

struct Footprint {
  core::Points3 normals;        ///< Per node, the unit mean normal over its contact patch.
  std::vector<double> turn_deg;  ///< Per node, how far the patch normal may turn (degrees).
  /// Per node (with fingertip_radius > 0), a concave crease's second face comes within
  /// crease_margin of the sphere resting on it: under a fraction of a millimetre of pose error
  /// the fingertip lands on that face instead, so no cone, however narrow, describes the contact
  /// (the planner leaves these nodes out).
  std::vector<bool> crease;
};

/// For every node: the mean of the nodes' normals within patch_radius, and the turn that patch
/// normal may make under the pose's error: rotation_error_deg + (position_error / window) *
/// (largest angle between its patch normal and those of the nodes within `window`: the
/// footprint's spread scaled to the expected position error; large on and near edges, ribs and
/// corners, small on faces and gentle curves). With fingertip_radius > 0, at least the largest
/// angle to a crease's second face within crease_margin of the sphere on the node. Nodes are the
/// oriented surface samples of one object (any frame), spaced finer than `window`.
Footprint ComputeFootprint(const core::SurfaceNodes& nodes, const FootprintParams& params = {});

/// The friction coefficient each node's cone keeps: tan(atan(mu) - turn), at least `floor`.
std::vector<double> FootprintFriction(const Footprint& footprint, double mu, double floor = 0.05);

}  // namespace stablegrasp::grasp
