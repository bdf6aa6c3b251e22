#include "grasp/footprint.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/error.h"
#include "core/point_grid.h"

namespace stablegrasp::grasp {

Footprint ComputeFootprint(const core::SurfaceNodes& nodes, const FootprintParams& p) {
  core::ThrowInputErrorUnless(p.patch_radius > 0 && p.window > 0 && p.position_error >= 0 &&
                                  p.rotation_error_deg >= 0 && p.fingertip_radius >= 0 &&
                                  p.crease_margin >= 0 && p.crease_angle_deg >= 0,
                              "footprint: radii > 0, errors, fingertip radius and crease limits >= 0");
  const Eigen::Index n = nodes.positions.cols();
  const double cell = std::max(p.patch_radius, p.window);
  core::PointGrid grid(cell);
  for (Eigen::Index i = 0; i < n; ++i) grid.Insert(static_cast<int>(i), nodes.positions.col(i));
  Footprint out;
  out.normals.resize(3, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d pi = nodes.positions.col(i);
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    grid.ForEachNear(pi, [&](int j) {
      if ((nodes.positions.col(j) - pi).norm() <= p.patch_radius) sum += nodes.normals.col(j);
      return true;
    });
    out.normals.col(i) = sum.norm() > 1e-12 ? Eigen::Vector3d(sum.normalized())
                                            : Eigen::Vector3d(nodes.normals.col(i).normalized());
  }
  out.turn_deg.assign(static_cast<size_t>(n), p.rotation_error_deg);
  const double scale = p.position_error / p.window;
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d pi = nodes.positions.col(i), mi = out.normals.col(i);
    double widest = 0;  // cosine of the largest angle, as 1 - cos
    grid.ForEachNear(pi, [&](int j) {
      if ((nodes.positions.col(j) - pi).norm() <= p.window)
        widest = std::max(widest, 1 - std::clamp(mi.dot(out.normals.col(j)), -1.0, 1.0));
      return true;
    });
    out.turn_deg[static_cast<size_t>(i)] += scale * std::acos(1 - widest) * 180 / std::numbers::pi;
  }
  out.crease.assign(static_cast<size_t>(n), false);
  if (p.fingertip_radius > 0) {
    const double reach = p.fingertip_radius + p.crease_margin;
    const double min_cos = std::cos(p.crease_angle_deg * std::numbers::pi / 180);
    core::PointGrid wide(reach);
    for (Eigen::Index i = 0; i < n; ++i) wide.Insert(static_cast<int>(i), nodes.positions.col(i));
    for (Eigen::Index i = 0; i < n; ++i) {
      // The samples' own normals: a patch normal near an edge leans, and its tangent plane with it.
      const Eigen::Vector3d pi = nodes.positions.col(i), mi = nodes.normals.col(i).normalized();
      const Eigen::Vector3d centre = pi + p.fingertip_radius * mi;
      double lowest_cos = 1;
      wide.ForEachNear(centre, [&](int j) {
        const Eigen::Vector3d pj = nodes.positions.col(j), mj = nodes.normals.col(j).normalized();
        // Rising above the tangent plane (by more than a sample's rounding), near the sphere,
        // facing another way: a second face the sphere may meet.
        if ((pj - pi).dot(mi) > 0.1 * p.crease_margin && (pj - centre).norm() < reach &&
            mi.dot(mj) < min_cos)
          lowest_cos = std::min(lowest_cos, mi.dot(mj));
        return true;
      });
      if (lowest_cos == 1) continue;
      out.crease[static_cast<size_t>(i)] = true;
      out.turn_deg[static_cast<size_t>(i)] =
          std::max(out.turn_deg[static_cast<size_t>(i)],
                   std::acos(std::clamp(lowest_cos, -1.0, 1.0)) * 180 / std::numbers::pi);
    }
  }
  return out;
}

std::vector<double> FootprintFriction(const Footprint& footprint, double mu, double floor) {
  floor = std::min(floor, mu);
  std::vector<double> out(footprint.turn_deg.size());
  const double cone = std::atan(mu);
  for (size_t i = 0; i < out.size(); ++i)
    out[i] = std::clamp(
        std::tan(std::max(0.0, cone - footprint.turn_deg[i] * std::numbers::pi / 180)), floor, mu);
  return out;
}

}  // namespace stablegrasp::grasp
