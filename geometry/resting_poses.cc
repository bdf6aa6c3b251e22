#include "geometry/resting_poses.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/polygon2d.h"
#include "geometry/convex_hull.h"

namespace stablegrasp::geometry {
namespace {

/// Solid angle of triangle (a, b, c) seen from the origin (Van Oosterom and Strackee, 1983).
double SolidAngle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const double la = a.norm(), lb = b.norm(), lc = c.norm();
  const double num = std::abs(a.dot(b.cross(c)));
  const double den = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
  return 2 * std::atan2(num, den);
}

}  // namespace

std::vector<RestingPose> ComputeRestingPoses(const core::TriangleMesh& mesh,
                                             const Eigen::Vector3d& com, double min_margin) {
  std::vector<RestingPose> poses, marginal;
  for (const HullFacet& facet : ConvexHullFacets(mesh.vertices)) {
    const Eigen::Vector3d& n = facet.normal;
    // Face polygon in a 2-D frame of its plane, and the centre of mass projected onto it.
    const Eigen::Vector3d u = n.unitOrthogonal(), v = n.cross(u);
    std::vector<Eigen::Vector2d> uv;
    for (const auto& p : facet.vertices) uv.emplace_back(u.dot(p), v.dot(p));
    const double margin = core::StaticStabilityMargin(uv, {u.dot(com), v.dot(com)});
    if (margin <= 0) continue;
    const std::vector<int> order = core::ConvexHull2D(uv);
    double omega = 0;
    const auto& P = facet.vertices;
    for (size_t i = 1; i + 1 < order.size(); ++i)
      omega +=
          SolidAngle(P[static_cast<size_t>(order[0])] - com, P[static_cast<size_t>(order[i])] - com,
                     P[static_cast<size_t>(order[i + 1])] - com);
    RestingPose pose;
    pose.normal_O = n;
    pose.margin = margin;
    pose.probability = omega;
    pose.R_CO = Eigen::Quaterniond::FromTwoVectors(n, -Eigen::Vector3d::UnitZ()).toRotationMatrix();
    pose.height = -(pose.R_CO * mesh.vertices).row(2).minCoeff();
    (margin > min_margin ? poses : marginal).push_back(pose);
  }
  // Smooth parts (blobs) rest on tiny hull facets: take those when no face is clearly stable.
  if (poses.empty()) poses = std::move(marginal);
  double total = 0;
  for (const auto& p : poses) total += p.probability;
  for (auto& p : poses) p.probability /= total;
  std::sort(poses.begin(), poses.end(),
            [](const auto& a, const auto& b) { return a.probability > b.probability; });
  return poses;
}

core::Pose PlaceOnPlane(const RestingPose& pose, double x, double y, double yaw) {
  core::Pose X_CO = core::Pose::Identity();
  X_CO.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * pose.R_CO;
  X_CO.translation() = Eigen::Vector3d(x, y, pose.height);
  return X_CO;
}

}  // namespace stablegrasp::geometry
