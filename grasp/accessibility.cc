#include "grasp/accessibility.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <thread>

#include "core/error.h"
#include "core/process.h"
#include "grasp/friction_cone.h"

namespace stablegrasp::grasp {

std::string ToString(Access access) {
  switch (access) {
    case Access::kReachable:
      return "reachable";
    case Access::kTooCloseToBelt:
      return "too_close_to_belt";
    case Access::kBlockedByBelt:
      return "blocked_by_belt";
    case Access::kBlockedByNeighbour:
      return "blocked_by_neighbour";
    case Access::kBlockedBySelf:
      return "blocked_by_self";
  }
  return "unknown";
}

std::vector<int> Accessibility::ReachableNodes() const {
  std::vector<int> out;
  out.reserve(static_cast<size_t>(reachable()));
  for (size_t i = 0; i < access.size(); ++i)
    if (access[i] == Access::kReachable) out.push_back(static_cast<int>(i));
  return out;
}

namespace {

/// The rim directions of a ring, as cos/sin pairs.
std::vector<Eigen::Vector2d> RimDirections(const FingertipParams& p) {
  std::vector<Eigen::Vector2d> rim(static_cast<size_t>(p.rim_rays));
  for (int k = 0; k < p.rim_rays; ++k)
    rim[static_cast<size_t>(k)] = {std::cos(2 * std::numbers::pi * k / p.rim_rays),
                                   std::sin(2 * std::numbers::pi * k / p.rim_rays)};
  return rim;
}

bool IsBelt(const AccessScene& scene, int geometry) {
  return std::find(scene.belt_geometries.begin(), scene.belt_geometries.end(), geometry) !=
         scene.belt_geometries.end();
}

/// Rays in the cell frame, as Embree takes them.
struct RayBatch {
  Eigen::Matrix3Xf origins;
  Eigen::Matrix3Xf directions;
};

/// The 1 + 3 rim_rays rays of each node's capsule, node after node: the axis from the contact,
/// then the three rings (on the sphere through its centre, half a radius behind, outer).
RayBatch CapsuleRays(const core::SurfaceNodes& nodes, const std::vector<int>& which,
                     const core::Points3& approach, const FingertipParams& p,
                     const std::vector<Eigen::Vector2d>& rim) {
  const int capsule_rays = 1 + 3 * p.rim_rays;
  const int per_node = capsule_rays;
  const Eigen::Index rays = static_cast<Eigen::Index>(which.size()) * per_node;
  RayBatch batch{Eigen::Matrix3Xf(3, rays), Eigen::Matrix3Xf(3, rays)};
  Eigen::Matrix3Xf& origins = batch.origins;
  constexpr double kOffSurface = 2e-4;  // m, the axis ray starts this far off the contact
  // A third ring, neighbour_clearance outside the one through the centre, looks for other
  // products only (poses are estimates): on the object's side it would start inside the object
  // itself when the path is tilted.
  const double outer_radius = p.radius + p.neighbour_clearance;
  const double lower_radius = std::sqrt(0.75) * p.radius;
  for (size_t c = 0; c < which.size(); ++c) {
    const Eigen::Vector3d normal = nodes.normals.col(which[c]);
    const Eigen::Vector3d d = approach.col(static_cast<Eigen::Index>(c));
    const Eigen::Vector3d contact = nodes.positions.col(which[c]);
    const Eigen::Vector3d centre = contact + p.radius * normal;
    const Eigen::Vector3d u = TangentOf(d), v = d.cross(u);
    const Eigen::Index first = static_cast<Eigen::Index>(c) * per_node;
    origins.col(first) = (contact + kOffSurface * normal).cast<float>();
    for (int k = 0; k < p.rim_rays; ++k) {
      const Eigen::Vector2d& cs = rim[static_cast<size_t>(k)];
      const Eigen::Vector3d side = cs.x() * u + cs.y() * v;
      origins.col(first + 1 + k) = (centre + p.radius * side).cast<float>();
      origins.col(first + 1 + p.rim_rays + k) =
          (centre - 0.5 * p.radius * d + lower_radius * side).cast<float>();
      origins.col(first + 1 + 2 * p.rim_rays + k) = (centre + outer_radius * side).cast<float>();
    }
    batch.directions.middleCols(first, capsule_rays).colwise() = d.cast<float>();
  }
  return batch;
}

/// One batch, cut into contiguous chunks cast in parallel (Embree queries are thread-safe; the
/// result does not depend on the number of threads).
std::vector<geometry::RayHit> CastBatch(const geometry::Raycaster& scene, const RayBatch& batch,
                                        int threads_wanted) {
  const Eigen::Index rays = batch.origins.cols();
  std::vector<geometry::RayHit> hits(static_cast<size_t>(rays));
  const int threads = static_cast<int>(std::clamp<Eigen::Index>(
      threads_wanted > 0 ? threads_wanted : std::max(1u, std::thread::hardware_concurrency()), 1,
      std::max<Eigen::Index>(1, rays / 4096)));
  auto cast = [&](Eigen::Index begin, Eigen::Index end) {
    std::vector<geometry::RayHit> part;
    scene.Cast(batch.origins.middleCols(begin, end - begin),
               batch.directions.middleCols(begin, end - begin), part);
    std::copy(part.begin(), part.end(), hits.begin() + begin);
  };
  if (threads == 1) {
    cast(0, rays);
  } else {
    std::vector<std::thread> workers;
    for (int t = 0; t < threads; ++t)
      workers.emplace_back(cast, rays * t / threads, rays * (t + 1) / threads);
    for (std::thread& w : workers) w.join();
  }
  return hits;
}

/// The class of each of `nodes` capsules from the hits of its rays (CapsuleRays' order).
std::vector<Access> ClassifyCapsules(const AccessScene& scene, int object, size_t nodes,
                                     const RayBatch& batch,
                                     const std::vector<geometry::RayHit>& hits,
                                     const FingertipParams& p, bool object_is_proxy) {
  const int per_node = 1 + 3 * p.rim_rays;
  // Every ray runs to the top of the capsule, approach_distance beyond the fingertip's centre
  // (the axis from the contact: about a radius more).
  const float axis_reach = static_cast<float>(p.radius + p.approach_distance);
  const float rim_reach = static_cast<float>(p.approach_distance);
  const float lower_reach = static_cast<float>(0.5 * p.radius + p.approach_distance);
  std::vector<Access> out(nodes, Access::kReachable);
  for (size_t c = 0; c < nodes; ++c) {
    bool belt = false, neighbour = false, self = false;
    for (int k = 0; k < per_node; ++k) {
      const size_t ray = c * static_cast<size_t>(per_node) + static_cast<size_t>(k);
      const geometry::RayHit& h = hits[ray];
      if (h.geometry < 0 || (object_is_proxy && h.geometry == object)) continue;
      const bool outer = k > 2 * p.rim_rays;
      if (outer && h.geometry == object) continue;  // other products only
      // A ray that leaves a solid (its first hit faces along it: meshes are outward) started
      // inside it: blocked however far the exit is.
      const bool from_inside =
          h.normal.dot(batch.directions.col(static_cast<Eigen::Index>(ray))) > 0;
      const float reach = k == 0            ? axis_reach
                          : k <= p.rim_rays ? rim_reach
                          : !outer          ? lower_reach
                                            : rim_reach;
      if (h.distance > reach && !from_inside) continue;
      if (h.geometry == object)
        self = true;
      else if (IsBelt(scene, h.geometry))
        belt = true;
      else
        neighbour = true;
    }
    out[c] = belt        ? Access::kBlockedByBelt
             : neighbour ? Access::kBlockedByNeighbour
             : self      ? Access::kBlockedBySelf
                         : Access::kReachable;
  }
  return out;
}

/// The fingertip at the contact, for the nodes still free: 1 + rim_rays short rays (Embree stops
/// at radius + clearance) from its centre, towards the contact and 45 degrees off it.
void CheckFingertipOverlap(const AccessScene& scene, int object, const core::SurfaceNodes& nodes,
                           const std::vector<int>& which, const FingertipParams& p,
                           const std::vector<Eigen::Vector2d>& rim, std::vector<Access>& out) {
  std::vector<size_t> free;
  for (size_t c = 0; c < which.size(); ++c)
    if (out[c] == Access::kReachable) free.push_back(c);
  const int overlap_rays = 1 + p.rim_rays;
  Eigen::Matrix3Xf o2(3, static_cast<Eigen::Index>(free.size()) * overlap_rays);
  Eigen::Matrix3Xf d2(3, o2.cols());
  for (size_t f = 0; f < free.size(); ++f) {
    const size_t c = free[f];
    // Around the direction to the contact: the fingertip there is the same whatever its path.
    const Eigen::Vector3d n = nodes.normals.col(which[c]);
    const Eigen::Vector3d centre = nodes.positions.col(which[c]) + p.radius * n;
    const Eigen::Vector3d u = TangentOf(n), v = n.cross(u);
    const Eigen::Index first = static_cast<Eigen::Index>(f) * overlap_rays;
    o2.middleCols(first, overlap_rays).colwise() = centre.cast<float>();
    d2.col(first) = (-n).cast<float>();
    for (int k = 0; k < p.rim_rays; ++k) {
      const Eigen::Vector2d& cs = rim[static_cast<size_t>(k)];
      d2.col(first + 1 + k) = (std::sqrt(0.5) * (cs.x() * u + cs.y() * v - n)).cast<float>();
    }
  }
  std::vector<geometry::RayHit> near;
  scene.scene->Cast(o2, d2, near, 0.0f, static_cast<float>(p.radius + p.neighbour_clearance));
  for (size_t f = 0; f < free.size(); ++f)
    for (int k = 0; k < overlap_rays; ++k) {
      const geometry::RayHit& h =
          near[f * static_cast<size_t>(overlap_rays) + static_cast<size_t>(k)];
      if (h.geometry < 0 || h.geometry == object) continue;
      const bool belt = IsBelt(scene, h.geometry);
      out[free[f]] = belt ? Access::kBlockedByBelt : Access::kBlockedByNeighbour;
      break;
    }
}

/// Casts the fingertip capsule of every node in `which` along its approach direction
/// (`approach.col(k)` for which[k]) and classifies it.
std::vector<Access> CastCapsules(const AccessScene& scene, int object,
                                 const core::SurfaceNodes& nodes, const std::vector<int>& which,
                                 const core::Points3& approach, const FingertipParams& p,
                                 bool object_is_proxy) {
  const std::vector<Eigen::Vector2d> rim = RimDirections(p);
  // Per node: the axis from the contact, and two rings on the fingertip sphere (centre r off the
  // contact along the normal): the one across the approach direction through the centre (radius
  // r) and one half a radius behind it (radius 0.87 r). Rings rather than a cylinder from the
  // contact's level: a textured surface (knurls, ribs) would hide its own rim.
  // Then, for the nodes still free, the fingertip at the contact itself (CheckFingertipOverlap):
  // another product within its radius plus the clearance overlaps it (a contact in the crevice
  // between two touching products). Its own object is met there by design and does not count.
  const RayBatch batch = CapsuleRays(nodes, which, approach, p, rim);
  const std::vector<geometry::RayHit> hits = CastBatch(*scene.scene, batch, p.threads);
  std::vector<Access> out =
      ClassifyCapsules(scene, object, which.size(), batch, hits, p, object_is_proxy);
  CheckFingertipOverlap(scene, object, nodes, which, p, rim, out);
  return out;
}

/// The approaches of one attempt: the pending nodes and their directions, the normals tilted up
/// by `tilt` degrees.
struct Attempt {
  std::vector<int> which;
  core::Points3 dirs;
};

Attempt TiltedApproaches(const core::SurfaceNodes& nodes, const std::vector<int>& pending,
                         double tilt) {
  const double a = tilt * std::numbers::pi / 180;
  Attempt attempt;
  std::vector<int>& which = attempt.which;
  core::Points3& dirs = attempt.dirs;
  dirs.resize(3, static_cast<Eigen::Index>(pending.size()));
  for (const int i : pending) {
    const Eigen::Vector3d normal = nodes.normals.col(i);
    Eigen::Vector3d up = Eigen::Vector3d::UnitZ() - normal.z() * normal;
    if (tilt > 0 && up.norm() < 0.2) continue;  // facing up or down already: nothing to tilt
    Eigen::Vector3d d = normal;
    if (tilt > 0) d = (std::cos(a) * normal + std::sin(a) * up.normalized()).normalized();
    dirs.col(static_cast<Eigen::Index>(which.size())) = d;
    which.push_back(i);
  }
  dirs.conservativeResize(3, static_cast<Eigen::Index>(which.size()));
  return attempt;
}

/// Records an attempt's classes in `out`: a freed node takes the attempt's approach, a blocked one
/// keeps its straight approach's class. Returns the nodes still blocked.
std::vector<int> RecordAttempt(const Attempt& attempt, const std::vector<Access>& result,
                               double tilt, Accessibility& out) {
  std::vector<int> still;
  for (size_t k = 0; k < attempt.which.size(); ++k) {
    const int i = attempt.which[k];
    if (result[k] == Access::kReachable) {
      out.access[static_cast<size_t>(i)] = Access::kReachable;
      out.approach.col(i) = attempt.dirs.col(static_cast<Eigen::Index>(k));
    } else {
      if (tilt == 0) out.access[static_cast<size_t>(i)] = result[k];
      still.push_back(i);
    }
  }
  return still;
}

/// Marks the nodes whose fingertip would touch the belt at the contact; returns the others.
std::vector<int> ClearOfBelt(const AccessScene& scene, const core::SurfaceNodes& nodes,
                             const FingertipParams& p, Accessibility& out) {
  const Eigen::Index n = nodes.positions.cols();
  std::vector<int> pending;
  pending.reserve(static_cast<size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d centre = nodes.positions.col(i) + p.radius * nodes.normals.col(i);
    if (centre.z() - scene.belt_height < p.radius + p.belt_clearance)
      out.access[static_cast<size_t>(i)] = Access::kTooCloseToBelt;
    else
      pending.push_back(static_cast<int>(i));
  }
  return pending;
}

}  // namespace

Accessibility ComputeAccessibility(const AccessScene& scene, int object,
                                   const core::SurfaceNodes& nodes, const FingertipParams& p,
                                   bool object_is_proxy) {
  const auto start = core::Clock::now();
  core::ThrowInputErrorUnless(scene.scene != nullptr, "accessibility needs a scene");
  core::ThrowInputErrorUnless(p.radius > 0 && p.approach_distance > 0 && p.rim_rays >= 0 &&
                                  p.tilt_step_deg > 0 && p.max_tilt_deg >= 0 && p.max_tilt_deg < 90,
                              "fingertip radius and approach distance must be positive, tilts "
                              "in [0, 90) degrees");
  Accessibility out;
  out.access.assign(static_cast<size_t>(nodes.positions.cols()), Access::kReachable);
  out.approach = nodes.normals;
  std::vector<int> pending = ClearOfBelt(scene, nodes, p, out);
  // Straight along the normal first; a node that is blocked is tried again with its approach
  // tilted up (towards +z of the cell), tilt_step_deg at a time up to max_tilt_deg: a finger
  // may come in from above a low neighbour. The first free direction is the node's approach; the
  // class reported for a node never freed is that of its straight approach.
  for (double tilt = 0; tilt <= p.max_tilt_deg + 1e-9 && !pending.empty();
       tilt += p.tilt_step_deg) {
    const Attempt attempt = TiltedApproaches(nodes, pending, tilt);
    const std::vector<Access> result =
        CastCapsules(scene, object, nodes, attempt.which, attempt.dirs, p, object_is_proxy);
    pending = RecordAttempt(attempt, result, tilt, out);
  }
  for (const Access a : out.access) ++out.counts[static_cast<size_t>(a)];
  out.time_ms = core::MillisecondsSince(start);
  return out;
}

namespace {

/// Smallest distance between segments [a0, a1] and [b0, b1] (clamped closest points).
double SegmentDistance(const Eigen::Vector3d& a0, const Eigen::Vector3d& a1,
                       const Eigen::Vector3d& b0, const Eigen::Vector3d& b1) {
  const Eigen::Vector3d d1 = a1 - a0, d2 = b1 - b0, r = a0 - b0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  const double c = d1.dot(r), b = d1.dot(d2), denom = a * e - b * b;
  double s = denom > 1e-18 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
  double t = (b * s + f) / e;
  if (t < 0) {
    t = 0, s = std::clamp(-c / a, 0.0, 1.0);
  } else if (t > 1) {
    t = 1, s = std::clamp((b - c) / a, 0.0, 1.0);
  }
  return ((a0 + s * d1) - (b0 + t * d2)).norm();
}

}  // namespace

bool ApproachPathsClear(const Eigen::Vector3d& p1, const Eigen::Vector3d& n1,
                        const Eigen::Vector3d& p2, const Eigen::Vector3d& n2,
                        const FingertipParams& p) {
  return ApproachPathsClear(p1, n1, n1, p2, n2, n2, p);
}

bool ApproachPathsClear(const Eigen::Vector3d& p1, const Eigen::Vector3d& n1,
                        const Eigen::Vector3d& d1, const Eigen::Vector3d& p2,
                        const Eigen::Vector3d& n2, const Eigen::Vector3d& d2,
                        const FingertipParams& p) {
  const Eigen::Vector3d c1 = p1 + p.radius * n1, c2 = p2 + p.radius * n2;
  return SegmentDistance(c1, c1 + p.approach_distance * d1, c2, c2 + p.approach_distance * d2) >=
         2 * p.radius;
}

}  // namespace stablegrasp::grasp
