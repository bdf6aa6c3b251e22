#pragma once
/// @file Which surface nodes a fingertip can reach in the scene: the fingertip (a sphere) comes in
/// along the node's outward normal, so the capsule it sweeps from the contact out to the approach
/// distance must be free of the belt, the other products and the object itself (Embree ray casts
/// through geometry::Raycaster; the paper assumed every node reachable).

#include <array>
#include <string>
#include <vector>

#include "core/types.h"
#include "geometry/raycaster.h"

namespace stablegrasp::grasp {

struct FingertipParams {
  double radius{0.004};              ///< m, fingertip (sphere) radius.
  double approach_distance{0.04};    ///< m, free path the fingertip needs beyond the contact.
  int rim_rays{8};                   ///< Rays per ring of the capsule, besides the one on its axis.
  double belt_clearance{0.001};      ///< m, gap the fingertip keeps above the belt.
  /// m, gap the fingertip keeps from other products at its contact and along its path (poses
  /// are estimates).
  double neighbour_clearance{0.001};
  /// Threads casting the batch (results do not depend on it); 0 = one per core. One by default:
  /// starting threads costs more than it saves on a scan's objects of about 1,000 nodes
  /// (docs/results.md, "Code comments").
  int threads{1};
  /// A node blocked straight along its normal is tried with the approach tilted up (towards +z)
  /// by tilt_step_deg at a time, up to max_tilt_deg (0: straight only).
  double max_tilt_deg{60};
  double tilt_step_deg{30};
};

/// Why a node is or is not reachable.
enum class Access : uint8_t {
  kReachable = 0,
  kTooCloseToBelt,    ///< The fingertip at the contact would touch the belt.
  kBlockedByBelt,     ///< The approach path hits the belt or its rails.
  kBlockedByNeighbour,  ///< ... another product.
  kBlockedBySelf,     ///< ... the object itself (a recess narrower than the fingertip).
};
inline constexpr int kAccessClasses = 5;
std::string ToString(Access access);

/// The scene the fingertips move in: the Embree scene (cell frame) and what its geometry ids are.
struct AccessScene {
  const geometry::Raycaster* scene{nullptr};
  std::vector<int> belt_geometries;  ///< Belt surface and rails.
  double belt_height{0};             ///< m, z of the belt surface in the cell.
};

struct Accessibility {
  std::vector<Access> access;  ///< Per node.
  std::array<int, kAccessClasses> counts{};  ///< Nodes per class, indexed by Access.
  /// Per node, the unit direction of the fingertip's free path away from the contact (the
  /// fingertip comes in along its negative): the normal, or tilted up when that was blocked.
  core::Points3 approach;
  int reachable() const { return counts[0]; }
  std::vector<int> ReachableNodes() const;  ///< Indices of the reachable nodes, ascending.
  double time_ms{0};
};

/// Tests every node (cell frame, outward unit normals) of the object with geometry id `object` in
/// `scene` (outward-oriented meshes): the fingertip sphere touching the node must clear the belt
/// and, by neighbour_clearance, every other product (1 + rim_rays rays from its centre, towards
/// the contact and 45 degrees off it), and 1 + 3 rim_rays rays along the approach, from the
/// contact and from three rings (on the fingertip sphere across the approach through its centre
/// and half a radius behind it, and neighbour_clearance outside the first, for other products
/// only), must reach approach_distance beyond the sphere's centre without a hit (a ray that starts
/// inside a solid is blocked however far its exit). Rays sample: a thin
/// edge between them can slip through, so a planned grasp's contacts are checked again by the
/// finer sweep of grasp::LandFingertips. The approach is the normal, or tilted up when that is blocked
/// (see FingertipParams). All rays of one attempt go to Embree as one batch.
/// With `object_is_proxy`, the object's geometry is only a stand-in for the neighbours (a box
/// around a model-free product's points): its own nodes ignore it.
Accessibility ComputeAccessibility(const AccessScene& scene, int object,
                                   const core::SurfaceNodes& nodes_C,
                                   const FingertipParams& params = {},
                                   bool object_is_proxy = false);

/// True when the approach capsules of two fingertips (contacts p, outward normals n) keep apart:
/// the fingers of one hand must not cross on their way in.
bool ApproachPathsClear(const Eigen::Vector3d& p1, const Eigen::Vector3d& n1,
                        const Eigen::Vector3d& p2, const Eigen::Vector3d& n2,
                        const FingertipParams& params = {});
/// The same with approach directions d (the paths run along d from the fingertips' centres).
bool ApproachPathsClear(const Eigen::Vector3d& p1, const Eigen::Vector3d& n1,
                        const Eigen::Vector3d& d1, const Eigen::Vector3d& p2,
                        const Eigen::Vector3d& n2, const Eigen::Vector3d& d2,
                        const FingertipParams& params = {});

}  // namespace stablegrasp::grasp
