#include "registration/ppf.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/error.h"
#include "core/point_grid.h"
#include "core/work_clock.h"
#include "registration/work_costs.h"

namespace stablegrasp::registration {
namespace {

constexpr double kPi = std::numbers::pi;

/// The rotation taking `n` onto +x and the translation taking `p` to the origin after it.
core::Pose AlignToX(const Eigen::Vector3d& p, const Eigen::Vector3d& n) {
  core::Pose T = core::Pose::Identity();
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX();
  const Eigen::Vector3d axis = n.cross(x);
  const double s = axis.norm(), c = n.dot(x);
  if (s < 1e-12)
    T.linear() = c > 0 ? Eigen::Matrix3d::Identity()
                       : Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitY()).toRotationMatrix();
  else
    T.linear() = Eigen::AngleAxisd(std::atan2(s, c), axis / s).toRotationMatrix();
  T.translation() = -(T.linear() * p);
  return T;
}

/// The angle of q about +x in the frame T aligned to a reference point.
double ThetaOf(const core::Pose& T, const Eigen::Vector3d& q) {
  const Eigen::Vector3d a = T * q;
  return std::atan2(a.z(), a.y());
}

double AngleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.dot(b), -1.0, 1.0));
}

/// The hash of a pair's feature (distance, angle of each normal to the pair's line, angle between
/// the normals); false for coincident points or a pair farther apart than the table holds.
bool FeatureKey(const Eigen::Vector3d& p1, const Eigen::Vector3d& n1, const Eigen::Vector3d& p2,
                const Eigen::Vector3d& n2, double distance_step, int bins, uint32_t& key) {
  const Eigen::Vector3d d = p2 - p1;
  const double dist = d.norm();
  if (dist < 1e-9) return false;
  const int dq = static_cast<int>(dist / distance_step);
  if (dq > 255) return false;
  const Eigen::Vector3d u = d / dist;
  auto q = [bins](double angle) {
    return std::min(bins - 1, static_cast<int>(angle / kPi * bins));
  };
  const uint32_t b = static_cast<uint32_t>(bins);
  key = ((static_cast<uint32_t>(dq) * b + static_cast<uint32_t>(q(AngleBetween(n1, u)))) * b +
         static_cast<uint32_t>(q(AngleBetween(n2, u)))) * b +
        static_cast<uint32_t>(q(AngleBetween(n1, n2)));
  return true;
}

double Wrap(double a) {
  a = std::fmod(a, 2 * kPi);
  return a < 0 ? a + 2 * kPi : a;
}

/// Poses that agree (rotation and translation within the limits) pooled, most votes first; each
/// cluster keeps the pose of its strongest member.
std::vector<PpfPose> ClusterPoses(std::vector<PpfPose> poses, double max_angle, double max_shift,
                                  int keep) {
  std::stable_sort(poses.begin(), poses.end(),
                   [](const PpfPose& a, const PpfPose& b) { return a.votes > b.votes; });
  std::vector<PpfPose> clusters;
  for (const PpfPose& p : poses) {
    bool joined = false;
    for (PpfPose& c : clusters) {
      const double shift = (c.X_SM.translation() - p.X_SM.translation()).norm();
      if (shift > max_shift) continue;
      const double turn = Eigen::AngleAxisd(c.X_SM.linear().transpose() * p.X_SM.linear()).angle();
      if (turn > max_angle) continue;
      c.votes += p.votes;
      joined = true;
      break;
    }
    if (!joined) clusters.push_back(p);
  }
  std::stable_sort(clusters.begin(), clusters.end(),
                   [](const PpfPose& a, const PpfPose& b) { return a.votes > b.votes; });
  if (static_cast<int>(clusters.size()) > keep) clusters.resize(static_cast<size_t>(keep));
  return clusters;
}

}  // namespace

core::SurfaceNodes ThinNodes(const core::SurfaceNodes& nodes, double step) {
  core::ThrowInputErrorUnless(nodes.normals.cols() == nodes.positions.cols() && step > 0,
                              "point pair features need a normal per point and a positive step");
  std::unordered_map<int64_t, int> taken;
  std::vector<int> keep;
  for (int i = 0; i < nodes.size(); ++i) {
    const Eigen::Array3i c = (nodes.positions.col(i) / step).array().floor().cast<int>();
    if (taken.emplace(core::PointGrid::CellKey(c), i).second) keep.push_back(i);
  }
  return {nodes.positions(Eigen::all, keep), nodes.normals(Eigen::all, keep)};
}

PpfModel::PpfModel(const core::SurfaceNodes& samples_O, double diameter, const PpfParams& params)
    : params_(params), diameter_(diameter) {
  model_ = ThinNodes(samples_O, params.sampling * diameter);
  const double step = params.distance_step * diameter;
  for (int r = 0; r < model_.size(); ++r) {
    const Eigen::Vector3d pr = model_.positions.col(r), nr = model_.normals.col(r);
    const core::Pose T = AlignToX(pr, nr);
    for (int i = 0; i < model_.size(); ++i) {
      uint32_t key;
      if (i == r ||
          !FeatureKey(pr, nr, model_.positions.col(i), model_.normals.col(i), step,
                      params.angle_bins, key))
        continue;
      table_[key].push_back({r, static_cast<float>(ThetaOf(T, model_.positions.col(i)))});
    }
  }
}

std::vector<PpfPose> PpfModel::Match(const core::SurfaceNodes& scene_in) const {
  const core::SurfaceNodes scene = ThinNodes(scene_in, params_.sampling * diameter_);
  const double step = params_.distance_step * diameter_;
  const int bins = params_.angle_bins;
  core::PointGrid grid(diameter_);
  for (int i = 0; i < scene.size(); ++i) grid.Insert(i, scene.positions.col(i));
  std::vector<float> votes(static_cast<size_t>(model_.size()) * static_cast<size_t>(bins));
  std::vector<PpfPose> poses;
  double pairs = 0, cast = 0;
  for (int r = 0; r < scene.size(); r += std::max(1, params_.reference_stride)) {
    const Eigen::Vector3d sr = scene.positions.col(r), nr = scene.normals.col(r);
    const core::Pose T_s = AlignToX(sr, nr);
    std::fill(votes.begin(), votes.end(), 0.0f);
    grid.ForEachNear(sr, [&](int i) {
      uint32_t key;
      if (i == r || (scene.positions.col(i) - sr).norm() > diameter_ ||
          !FeatureKey(sr, nr, scene.positions.col(i), scene.normals.col(i), step, bins, key))
        return true;
      ++pairs;
      const auto it = table_.find(key);
      if (it == table_.end()) return true;
      cast += static_cast<double>(it->second.size());
      const double theta_s = ThetaOf(T_s, scene.positions.col(i));
      for (const Entry& e : it->second) {
        const int a = std::min(bins - 1, static_cast<int>(Wrap(theta_s - e.theta) / (2 * kPi) * bins));
        votes[static_cast<size_t>(e.point) * static_cast<size_t>(bins) + static_cast<size_t>(a)] += 1;
      }
      return true;
    });
    const auto best = std::max_element(votes.begin(), votes.end());
    if (*best <= 0) continue;
    const int m = static_cast<int>((best - votes.begin()) / bins);
    const int a = static_cast<int>((best - votes.begin()) % bins);
    const double alpha = (a + 0.5) * 2 * kPi / bins;
    const core::Pose T_m = AlignToX(model_.positions.col(m), model_.normals.col(m));
    const core::Pose R_x(Eigen::AngleAxisd(alpha, Eigen::Vector3d::UnitX()));
    poses.push_back({T_s.inverse() * R_x * T_m, *best});
  }
  core::WorkClock::Charge(kPairUs * pairs + kVoteUs * cast +
                          kVoteUs * static_cast<double>(votes.size()) * (pairs > 0 ? 1 : 0));
  return ClusterPoses(std::move(poses), params_.cluster_angle_deg * kPi / 180,
                      params_.cluster_distance * diameter_, params_.max_poses);
}

}  // namespace stablegrasp::registration
