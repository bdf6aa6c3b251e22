#include "evaluation/pose_errors.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace stablegrasp::evaluation {
namespace {


/// The model's symmetry transforms to compare an estimate `R_e` against the truth `R_g` with: the
/// discrete ones, and for a continuous symmetry about z a 5-degree grid plus the rotation that
/// brings R_g closest to R_e (maximising tr(R_e^T R_g Rz(a)) in closed form), so a rotation error
/// is not rounded to the grid.
std::vector<Eigen::Matrix4d> SymmetryTransforms(const geometry::Symmetry& s,
                                                const Eigen::Matrix3d& R_e,
                                                const Eigen::Matrix3d& R_g) {
  std::vector<Eigen::Matrix4d> out{Eigen::Matrix4d::Identity()};
  if (s.continuous_z) {
    const Eigen::Matrix3d R = R_e.transpose() * R_g;
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    T.topLeftCorner<3, 3>() = Eigen::AngleAxisd(std::atan2(R(0, 1) - R(1, 0), R(0, 0) + R(1, 1)),
                                                Eigen::Vector3d::UnitZ())
                                  .toRotationMatrix();
    out.push_back(T);
  }
  if (s.continuous_z)
    for (int k = 1; k < 72; ++k) {
      Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
      T.topLeftCorner<3, 3>() =
          Eigen::AngleAxisd(2 * std::numbers::pi * k / 72, Eigen::Vector3d::UnitZ())
              .toRotationMatrix();
      out.push_back(T);
    }
  for (const auto& T : s.discrete) out.push_back(T);
  return out;
}

}  // namespace

core::Points3 PoseErrorPoints(const core::TriangleMesh& mesh) {
  const Eigen::Index step = std::max<Eigen::Index>(1, mesh.vertices.cols() / 1500);
  core::Points3 pts(3, (mesh.vertices.cols() + step - 1) / step);
  for (Eigen::Index i = 0, j = 0; i < mesh.vertices.cols(); i += step)
    pts.col(j++) = mesh.vertices.col(i);
  return pts;
}

PoseErrors ComparePoses(const core::Points3& pts, const geometry::Symmetry& symmetry,
                        const core::Pose& X_e, const core::Pose& X_g) {
  PoseErrors out;
  const core::Points3 pe = X_e * pts, pg = X_g * pts;
  out.add_mm = 1e3 * (pe - pg).colwise().norm().mean();
  double s = 0;
  for (Eigen::Index i = 0; i < pe.cols(); ++i)
    s += (pg.colwise() - pe.col(i)).colwise().norm().minCoeff();
  out.adds_mm = 1e3 * s / static_cast<double>(pe.cols());
  double m = std::numeric_limits<double>::infinity(), r = m;
  for (const auto& T : SymmetryTransforms(symmetry, X_e.linear(), X_g.linear())) {
    core::Pose S = core::Pose::Identity();
    S.matrix() = T;
    const core::Pose X_gs = X_g * S;
    const double d = (pe - X_gs * pts).colwise().norm().maxCoeff();
    if (d < m) m = d, out.symmetry = S;
    r = std::min(r, Eigen::AngleAxisd(X_e.linear().transpose() * X_gs.linear()).angle());
  }
  out.mssd_mm = 1e3 * m;
  out.rotation_deg = r * 180 / std::numbers::pi;
  out.translation_mm = 1e3 * (X_e.translation() - X_g.translation()).norm();
  return out;
}

std::vector<int> PairNearestFirst(std::vector<std::tuple<double, size_t, size_t>> candidates,
                                  size_t a_count, size_t b_count) {
  std::sort(candidates.begin(), candidates.end());
  std::vector<int> match(a_count, -1);
  std::vector<bool> taken(b_count, false);
  for (const auto& [d, a, b] : candidates)
    if (match[a] < 0 && !taken[b]) match[a] = static_cast<int>(b), taken[b] = true;
  return match;
}

}  // namespace stablegrasp::evaluation
