#pragma once
/// @file Where fingertips really land, and whether the grasp then holds: a planned grasp checked
/// in a scene it was not planned in (the true scene of generated data, or a perturbed one). Each
/// fingertip, a sphere, moves in along its planned approach until it touches something (Embree
/// ray casts through geometry::Raycaster); its contact is the point it touches first, with the
/// surface normal averaged over its contact patch; closure and the Static Stability Margin are
/// then computed at those contacts with the true centre of mass. Nothing here assumes the
/// planned contacts lie on the surface: that is what it measures.

#include <optional>
#include <string>
#include <vector>

#include "core/types.h"
#include "grasp/accessibility.h"
#include "grasp/planner.h"

namespace stablegrasp::grasp {

struct LandingParams {
  double radius{0.004};            ///< m, the fingertip sphere.
  double approach_distance{0.04};  ///< m, free path the finger needs above its fingertip's centre.
  /// m: the fingertip starts approach_distance before its planned position (the free path the
  /// planner checked) and travels at most travel_margin beyond it; touching nothing by then is a
  /// miss. Stopping early, it needs approach_distance free above where it stopped.
  double travel_margin{0.01};
  /// m, the fingertip's compliance: the surface within radius + patch_depth of its centre when it
  /// stops is its contact patch, and the patch's mean outward normal is the contact normal (on an
  /// edge, between the faces; on a face, the face's).
  double patch_depth{0.0005};
  int rings{12};  ///< Rings of rays over the fingertip's leading half (the sweep's resolution).
};

enum class Landing : uint8_t {
  kTouched = 0,     ///< Touched a product (which one: FingertipLanding::geometry).
  kMissed,          ///< Touched nothing within its travel.
  kBlockedByBelt,   ///< Met the belt or a rail first.
  kStartsInside,    ///< Its start, approach_distance back, is inside a solid.
  kPathBlocked,     ///< Touched, but the finger's path above its fingertip is not free.
};
std::string ToString(Landing landing);

struct FingertipLanding {
  Landing outcome{Landing::kMissed};
  int geometry{-1};  ///< Geometry id touched first (or blocking); -1 for none.
  Eigen::Vector3d centre{Eigen::Vector3d::Zero()};   ///< m, where the fingertip's centre stopped.
  Eigen::Vector3d contact{Eigen::Vector3d::Zero()};  ///< m, the point it touched first.
  Eigen::Vector3d normal{Eigen::Vector3d::Zero()};   ///< Outward unit normal, patch mean.
  /// m along the approach from the planned centre to where it stopped: > 0 stopped before its
  /// planned position (the surface is nearer than planned), < 0 went beyond it.
  double shortfall{0};
  int patch_rays{0};  ///< Rays that met the contact patch (the normal's support).
};

/// Moves each fingertip in along its approach: the planned contacts `planned_C` (cell frame,
/// outward normals; the planned centre is position + radius * normal) with their free-path
/// directions `free_path` (unit, away from the contact: the fingertip moves along its negative).
/// The sweep casts rays parallel to the motion from points on the sphere's leading half, then
/// again more finely around the first touch; the contact patch is sampled by rays from the
/// stopped centre. Geometries in scene.belt_geometries count as belt; every other one as a
/// product.
std::vector<FingertipLanding> LandFingertips(const AccessScene& scene,
                                             const core::SurfaceNodes& planned_C,
                                             const core::Points3& free_path,
                                             const LandingParams& params = {});

/// The scene a grasp is checked in, with what the check needs of each product.
struct HoldingScene {
  AccessScene access;
  /// Per geometry id, a product's centre of mass (cell frame); empty for the belt and rails.
  std::vector<std::optional<Eigen::Vector3d>> center_of_mass;
};

struct HoldParams {
  LandingParams landing;
  double mu{0.4};  ///< The friction the grasp was planned with.
  int cone_edges{8};
  double min_epsilon{1e-4};  ///< As the planner's final check.
  double torque_scale{0};    ///< 1/m, the planned grasp's (0: from the landing contacts).
  Eigen::Vector3d gravity{0, 0, -1};
};

struct HoldCheck {
  std::vector<FingertipLanding> fingers;
  int object{-1};  ///< Geometry id of the product most fingers touched; -1 for none.
  /// Every finger reached `object` or missed with nothing in its way: none met the belt, a rail or
  /// another product first, started inside a solid, or had its path above the fingertip blocked.
  bool accessible{false};
  bool landed{false};  ///< Every finger touched `object`.
  /// At the landing contacts with the true centre of mass; computed when landed.
  ContactQuality quality;
  double ssm_kept{0};  ///< quality.ssm / planned SSM (0 when the planned SSM is not positive).
  bool holds{false};   ///< accessible, landed, force closed (epsilon >= min_epsilon), SSM > 0.
  std::string reason;  ///< Why it does not hold; empty when it does.
};

/// The quality of a grasp at the contacts and patch normals where its fingertips landed (all of
/// them; >= 3), with `center_of_mass` and the friction, cones, torque scale and gravity of
/// `params`. @throws core::InputError for fewer than 3 landings.
ContactQuality QualityWhereLanded(const std::vector<FingertipLanding>& fingers,
                                  const Eigen::Vector3d& center_of_mass, const HoldParams& params);

/// Lands the fingertips of a planned grasp (see LandFingertips) and checks that it holds there.
/// @throws core::InputError for fewer than 3 contacts or mismatched sizes.
HoldCheck CheckGraspHolds(const HoldingScene& scene, const core::SurfaceNodes& planned_C,
                          const core::Points3& free_path, double planned_ssm,
                          const HoldParams& params = {});

}  // namespace stablegrasp::grasp
