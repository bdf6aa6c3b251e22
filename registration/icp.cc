#include "registration/icp.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>

#include "core/work_clock.h"
#include "registration/work_costs.h"

namespace stablegrasp::registration {

double LowestZ(const LibraryModel& m, const core::Pose& X_CO) {
  return (X_CO * m.samples.positions).row(2).minCoeff();
}

IcpResult Icp(const core::Points3& pts_C, const LibraryModel& m, const core::Pose& X0_CO,
              const IcpParams& params) {
  const double tau = params.max_distance;
  const bool planar = params.planar, on_belt = params.on_belt;
  const Eigen::Vector3d& camera_C = params.camera_C;
  IcpResult out;
  core::Pose& X_CO = out.X_CO;
  X_CO = X0_CO;
  const Eigen::Vector3d c = pts_C.rowwise().mean();
  const double bottom = on_belt ? LowestZ(m, X_CO) : 0;
  for (int it = 0; it < params.iterations; ++it) {
    // Past the deadline, the pose so far: each step only improves it.
    if (it > 0 && core::Past(params.deadline)) break;
    core::WorkClock::Charge(kIcpPointUs * static_cast<double>(pts_C.cols()));
    const core::Pose X_OC = X_CO.inverse();
    Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
    int used = 0;
    for (Eigen::Index i = 0; i < pts_C.cols(); ++i) {
      double d2 = 0;
      const int j = m.grid.Nearest(X_OC * pts_C.col(i), tau, &d2);
      if (j < 0) continue;
      const Eigen::Vector3d q = X_CO * m.samples.positions.col(j) - c;  // model point, cell
      const Eigen::Vector3d n = X_CO.linear() * m.samples.normals.col(j);
      if (on_belt && n.dot(camera_C - c - q) <= 0) continue;
      // Minimise sum (n . (p - (dR q + dt)))^2 over the small motion (w, dt) of the model.
      Eigen::Matrix<double, 6, 1> J;
      J << q.cross(n), n;
      if (planar) J(0) = J(1) = 0;
      if (planar && !params.free_height) J(5) = 0;
      if (on_belt) J(5) = 0;
      const double r = n.dot(pts_C.col(i) - c - q);
      A += J * J.transpose();
      b += J * r;
      ++used;
    }
    out.correspondences = used;
    if (used < 6) break;
    // Levenberg damping relative to the problem's scale; frozen coordinates get a pure ridge.
    const double lambda = 1e-6 * A.trace() / 6 + 1e-12;
    A.diagonal().array() += lambda;
    const Eigen::Matrix<double, 6, 1> x = A.ldlt().solve(b);
    if (!x.allFinite()) break;
    core::Pose dX = core::Pose::Identity();
    const double angle = x.head<3>().norm();
    if (angle > 0) dX.linear() = Eigen::AngleAxisd(angle, x.head<3>() / angle).toRotationMatrix();
    dX.translation() = c - dX.linear() * c + x.tail<3>();
    X_CO = dX * X_CO;
    ++out.steps;
    if (on_belt) X_CO.translation().z() += bottom - LowestZ(m, X_CO);
    if (x.head<3>().norm() < 1e-6 && x.tail<3>().norm() < 1e-7) {
      out.converged = true;
      break;
    }
  }
  return out;
}

}  // namespace stablegrasp::registration
