#include "grasp/landing.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <numbers>

#include "core/error.h"
#include "grasp/friction_cone.h"

namespace stablegrasp::grasp {

std::string ToString(Landing landing) {
  switch (landing) {
    case Landing::kTouched:
      return "touched";
    case Landing::kMissed:
      return "missed";
    case Landing::kBlockedByBelt:
      return "blocked_by_belt";
    case Landing::kStartsInside:
      return "starts_inside";
    case Landing::kPathBlocked:
      return "path_blocked";
  }
  return "unknown";
}

namespace {

constexpr double kPi = std::numbers::pi;

/// A unit vector at polar angle theta from `axis` and azimuth phi about it (u, v span the plane
/// across the axis).
Eigen::Vector3d Direction(const Eigen::Vector3d& axis, const Eigen::Vector3d& u,
                          const Eigen::Vector3d& v, double theta, double phi) {
  return std::cos(theta) * axis + std::sin(theta) * (std::cos(phi) * u + std::sin(phi) * v);
}

/// Polar and azimuth angles of the leading half's rays: `rings` rings from the pole to the rim,
/// each with rays spaced about as far apart as the rings.
std::vector<Eigen::Vector2d> HalfSphereAngles(int rings) {
  std::vector<Eigen::Vector2d> out;
  out.emplace_back(0.0, 0.0);
  for (int k = 1; k <= rings; ++k) {
    const double theta = 0.5 * kPi * k / rings;
    const int around = std::max(6, static_cast<int>(std::ceil(4.0 * rings * std::sin(theta))));
    for (int j = 0; j < around; ++j) out.emplace_back(theta, 2 * kPi * (j + 0.5 * (k % 2)) / around);
  }
  return out;
}

bool IsBelt(const AccessScene& scene, int geometry) {
  return std::find(scene.belt_geometries.begin(), scene.belt_geometries.end(), geometry) !=
         scene.belt_geometries.end();
}

/// The nearest hit of rays from `centre + radius * s` along `motion`, s over `angles` (polar,
/// azimuth about `motion`), within `travel`. A first hit from inside a solid (its normal along
/// the ray) is reported through `inside`.
struct SweepHit {
  double t{std::numeric_limits<double>::infinity()};
  int geometry{-1};
  Eigen::Vector2d angle{0, 0};
  Eigen::Vector3d point{Eigen::Vector3d::Zero()};
  int inside{-1};  ///< Geometry a ray started inside; -1 for none.
};

SweepHit Sweep(const geometry::Raycaster& caster, const Eigen::Vector3d& centre,
               const Eigen::Vector3d& motion, double radius,
               const std::vector<Eigen::Vector2d>& angles, double travel) {
  const Eigen::Vector3d u = TangentOf(motion), v = motion.cross(u);
  const Eigen::Index n = static_cast<Eigen::Index>(angles.size());
  Eigen::Matrix3Xf origins(3, n), directions(3, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector2d& a = angles[static_cast<size_t>(i)];
    origins.col(i) = (centre + radius * Direction(motion, u, v, a.x(), a.y())).cast<float>();
    directions.col(i) = motion.cast<float>();
  }
  std::vector<geometry::RayHit> hits;
  caster.Cast(origins, directions, hits);
  SweepHit best;
  for (Eigen::Index i = 0; i < n; ++i) {
    const geometry::RayHit& h = hits[static_cast<size_t>(i)];
    if (h.geometry < 0) continue;
    if (h.normal.dot(directions.col(i)) > 0) {  // leaves a solid: started inside it
      best.inside = h.geometry;
      continue;
    }
    if (h.distance <= travel && h.distance < best.t) {
      best.t = h.distance;
      best.geometry = h.geometry;
      best.angle = angles[static_cast<size_t>(i)];
      best.point = origins.col(i).cast<double>() + h.distance * motion;
    }
  }
  return best;
}

/// Mean outward normal of `geometry`'s surface within radius + depth of `centre`, sampled by rays
/// from the centre in a cone about the direction to the first touching point. Each ray (all stand
/// for the same solid angle) is weighted by how deep the surface it meets is inside radius + depth (the
/// fingertip's compliance pressed in: an edge's two faces count alike, a face's far rim little).
Eigen::Vector3d PatchNormal(const geometry::Raycaster& caster, int geometry,
                            const Eigen::Vector3d& centre, const Eigen::Vector3d& contact,
                            double radius, double depth, int& rays_hit) {
  const Eigen::Vector3d axis = (contact - centre).normalized();
  const Eigen::Vector3d u = TangentOf(axis), v = axis.cross(u);
  // A plane tangent to the sphere is within radius + depth out to this angle; beyond it only a
  // surface curving towards the fingertip can be.
  const double half_angle = std::acos(radius / (radius + depth)) + 10.0 * kPi / 180;
  // A sunflower spiral: evenly spread in solid angle with no preferred direction (rings of rays
  // sample an edge's narrow strips of patch unevenly).
  constexpr int kRays = 768;
  const double golden = kPi * (3 - std::sqrt(5.0));
  Eigen::Matrix3Xf origins(3, kRays), directions(3, kRays);
  origins.colwise() = centre.cast<float>();
  for (int i = 0; i < kRays; ++i) {
    const double cos_theta = 1 - (1 - std::cos(half_angle)) * (i + 0.5) / kRays;
    directions.col(i) = Direction(axis, u, v, std::acos(cos_theta), golden * i).cast<float>();
  }
  std::vector<geometry::RayHit> hits;
  caster.Cast(origins, directions, hits);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  rays_hit = 0;
  const double reach = radius + depth;
  for (size_t i = 0; i < hits.size(); ++i) {
    const geometry::RayHit& h = hits[i];
    if (h.geometry != geometry || h.distance >= reach) continue;
    sum += (reach - h.distance) * h.normal.cast<double>();
    ++rays_hit;
  }
  return rays_hit > 0 && sum.norm() > 1e-12 ? Eigen::Vector3d(sum.normalized())
                                            : Eigen::Vector3d((centre - contact).normalized());
}

/// True when the finger's path from `start` back along `free_path` over `length` (the rim of the
/// sphere and its back pole) meets nothing; `blocking` gets what it meets.
bool PathAboveFree(const geometry::Raycaster& caster, const Eigen::Vector3d& start,
                   const Eigen::Vector3d& free_path, double radius, double length, int& blocking) {
  if (length <= 0) return true;
  const Eigen::Vector3d u = TangentOf(free_path), v = free_path.cross(u);
  constexpr int kRim = 8;
  Eigen::Matrix3Xf origins(3, kRim + 1), directions(3, kRim + 1);
  directions.colwise() = free_path.cast<float>();
  origins.col(0) = (start + radius * free_path).cast<float>();
  for (int k = 0; k < kRim; ++k)
    origins.col(1 + k) =
        (start + radius * Direction(free_path, u, v, 0.5 * kPi, 2 * kPi * k / kRim)).cast<float>();
  std::vector<geometry::RayHit> hits;
  caster.Cast(origins, directions, hits);
  for (Eigen::Index i = 0; i <= kRim; ++i) {
    const geometry::RayHit& h = hits[static_cast<size_t>(i)];
    const bool inside = h.geometry >= 0 && h.normal.dot(directions.col(i)) > 0;
    if (h.geometry >= 0 && (inside || h.distance <= length)) {
      blocking = h.geometry;
      return false;
    }
  }
  return true;
}

}  // namespace

std::vector<FingertipLanding> LandFingertips(const AccessScene& scene,
                                             const core::SurfaceNodes& planned_C,
                                             const core::Points3& free_path,
                                             const LandingParams& p) {
  core::ThrowInputErrorUnless(scene.scene != nullptr, "landing needs a scene");
  core::ThrowInputErrorUnless(planned_C.normals.cols() == planned_C.positions.cols() &&
                                  free_path.cols() == planned_C.positions.cols(),
                              "landing: contacts, normals and approaches differ in number");
  core::ThrowInputErrorUnless(p.radius > 0 && p.approach_distance >= 0 && p.travel_margin > 0 &&
                                  p.patch_depth > 0 && p.rings >= 2,
                              "landing: radius, margin and patch depth must be > 0, rings >= 2");
  const std::vector<Eigen::Vector2d> coarse = HalfSphereAngles(p.rings);
  const double step = 0.5 * kPi / p.rings;  // angular spacing of the coarse rays
  std::vector<FingertipLanding> out(static_cast<size_t>(planned_C.positions.cols()));
  for (Eigen::Index i = 0; i < planned_C.positions.cols(); ++i) {
    FingertipLanding& f = out[static_cast<size_t>(i)];
    const Eigen::Vector3d d = free_path.col(i).normalized(), motion = -d;
    const Eigen::Vector3d planned =
        planned_C.positions.col(i) + p.radius * planned_C.normals.col(i).normalized();
    const double back = p.approach_distance;  // the free path the planner checked
    const Eigen::Vector3d start = planned + back * d;
    const double travel = back + p.travel_margin;
    SweepHit hit = Sweep(*scene.scene, start, motion, p.radius, coarse, travel);
    if (hit.inside >= 0) {
      f.outcome = Landing::kStartsInside;
      f.geometry = hit.inside;
      f.centre = start;
      f.shortfall = back;
      continue;
    }
    if (hit.geometry < 0) {
      f.outcome = Landing::kMissed;
      f.centre = start + travel * motion;
      f.shortfall = -p.travel_margin;
      continue;
    }
    // Finer around the first touch: a grid of a quarter of the coarse spacing, one spacing wide.
    std::vector<Eigen::Vector2d> fine;
    const Eigen::Vector3d u = TangentOf(motion), v = motion.cross(u);
    const Eigen::Vector3d s0 = Direction(motion, u, v, hit.angle.x(), hit.angle.y());
    const Eigen::Vector3d su = TangentOf(s0), sv = s0.cross(su);
    for (int a = -4; a <= 4; ++a)
      for (int b = -4; b <= 4; ++b) {
        const Eigen::Vector3d s = (s0 + std::tan(0.25 * step * a) * su +
                                   std::tan(0.25 * step * b) * sv).normalized();
        if (s.dot(motion) < 0) continue;  // behind the rim: cannot touch first
        const double theta = std::acos(std::clamp(s.dot(motion), -1.0, 1.0));
        fine.emplace_back(theta, std::atan2(s.dot(v), s.dot(u)));
      }
    const SweepHit refined = Sweep(*scene.scene, start, motion, p.radius, fine, travel);
    if (refined.geometry >= 0 && refined.t < hit.t) hit = refined;
    f.geometry = hit.geometry;
    f.centre = start + hit.t * motion;
    f.contact = hit.point;
    f.shortfall = back - hit.t;
    if (IsBelt(scene, hit.geometry)) {
      f.outcome = Landing::kBlockedByBelt;
      f.normal = (f.centre - f.contact).normalized();
      continue;
    }
    f.outcome = Landing::kTouched;
    f.normal = PatchNormal(*scene.scene, hit.geometry, f.centre, f.contact, p.radius,
                           p.patch_depth, f.patch_rays);
    // The finger above its fingertip: the sweep covered `hit.t` of the approach_distance it needs.
    int blocking = -1;
    if (!PathAboveFree(*scene.scene, start, d, p.radius, p.approach_distance - hit.t, blocking)) {
      f.outcome = Landing::kPathBlocked;
      f.geometry = blocking;
    }
  }
  return out;
}

ContactQuality QualityWhereLanded(const std::vector<FingertipLanding>& fingers,
                                  const Eigen::Vector3d& center_of_mass, const HoldParams& p) {
  core::ThrowInputErrorUnless(fingers.size() >= 3, "a grasp's quality needs at least 3 contacts");
  GraspProblem at;
  at.nodes.positions.resize(3, static_cast<Eigen::Index>(fingers.size()));
  at.nodes.normals.resize(3, static_cast<Eigen::Index>(fingers.size()));
  std::vector<int> all;
  for (size_t i = 0; i < fingers.size(); ++i) {
    at.nodes.positions.col(static_cast<Eigen::Index>(i)) = fingers[i].contact;
    at.nodes.normals.col(static_cast<Eigen::Index>(i)) = fingers[i].normal;
    all.push_back(static_cast<int>(i));
  }
  at.center_of_mass = center_of_mass;
  at.gravity = p.gravity;
  at.mu = p.mu;
  at.cone_edges = p.cone_edges;
  at.fingers = std::clamp(static_cast<int>(all.size()), 3, 5);
  at.torque_scale = p.torque_scale;
  return EvaluateContacts(at, all, p.min_epsilon);
}

HoldCheck CheckGraspHolds(const HoldingScene& scene, const core::SurfaceNodes& planned_C,
                          const core::Points3& free_path, double planned_ssm,
                          const HoldParams& p) {
  core::ThrowInputErrorUnless(planned_C.positions.cols() >= 3,
                              "a grasp to check needs at least 3 contacts");
  HoldCheck out;
  out.fingers = LandFingertips(scene.access, planned_C, free_path, p.landing);
  std::map<int, int> touches;
  for (const FingertipLanding& f : out.fingers)
    if (f.outcome == Landing::kTouched) touches[f.geometry]++;
  int most = 0;
  for (const auto& [geometry, count] : touches)
    if (count > most) most = count, out.object = geometry;
  out.accessible = true;
  out.landed = true;
  for (size_t i = 0; i < out.fingers.size(); ++i) {
    const FingertipLanding& f = out.fingers[i];
    const bool on_object = f.outcome == Landing::kTouched && f.geometry == out.object;
    out.landed = out.landed && on_object;
    if (on_object || f.outcome == Landing::kMissed) {
      if (f.outcome == Landing::kMissed && out.reason.empty())
        out.reason = "finger " + std::to_string(i) + " touched nothing within " +
                     std::to_string(static_cast<int>(std::lround(1e3 * p.landing.travel_margin))) +
                     " mm beyond its planned contact";
      continue;
    }
    out.accessible = false;
    const std::string what = f.outcome == Landing::kTouched ? "touched another product first"
                             : f.outcome == Landing::kBlockedByBelt ? "met the belt or a rail first"
                             : f.outcome == Landing::kStartsInside ? "starts inside a solid"
                                                                    : "has its path above blocked";
    if (out.reason.empty() || out.reason.find("touched nothing") != std::string::npos)
      out.reason = "finger " + std::to_string(i) + " " + what;
  }
  if (!out.landed) return out;
  const bool known = out.object >= 0 &&
                     static_cast<size_t>(out.object) < scene.center_of_mass.size() &&
                     scene.center_of_mass[static_cast<size_t>(out.object)].has_value();
  core::ThrowInputErrorUnless(known, "the touched product (geometry " + std::to_string(out.object) +
                                         ") has no centre of mass");
  out.quality = QualityWhereLanded(out.fingers,
                                   *scene.center_of_mass[static_cast<size_t>(out.object)], p);
  out.ssm_kept = planned_ssm > 0 ? out.quality.ssm / planned_ssm : 0.0;
  out.holds = out.accessible && out.quality.force_closure && out.quality.ssm > 0;
  if (!out.quality.force_closure) {
    char buf[160];
    std::snprintf(buf, sizeof(buf),
                  "not force closed where the fingertips land (epsilon %.2g, needs %.2g)",
                  out.quality.hull.epsilon, p.min_epsilon);
    out.reason = buf;
  } else if (out.quality.ssm <= 0) {
    char buf[160];
    std::snprintf(buf, sizeof(buf),
                  "the true centre of mass is outside the support polygon (SSM %.2f mm)",
                  1e3 * out.quality.ssm);
    out.reason = buf;
  } else if (out.holds) {
    out.reason.clear();
  }
  return out;
}

}  // namespace stablegrasp::grasp
