#include "registration/model_library.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "datasets/surface_nodes.h"

namespace stablegrasp::registration {

NearestGrid::NearestGrid(const core::Points3& points, double max_distance, double voxel)
    : points_(points) {
  if (points.cols() == 0) return;
  const Eigen::Vector3d lo = points.rowwise().minCoeff().array() - max_distance;
  const Eigen::Vector3d hi = points.rowwise().maxCoeff().array() + max_distance;
  voxel_ = std::max(voxel, (hi - lo).maxCoeff() / 1000);
  origin_ = lo;
  nx_ = static_cast<int64_t>(std::ceil((hi.x() - lo.x()) / voxel_)) + 1;
  ny_ = static_cast<int64_t>(std::ceil((hi.y() - lo.y()) / voxel_)) + 1;
  nz_ = static_cast<int64_t>(std::ceil((hi.z() - lo.z()) / voxel_)) + 1;
  nearest_.assign(static_cast<size_t>(nx_ * ny_ * nz_), -1);
  std::vector<float> best(nearest_.size(), std::numeric_limits<float>::infinity());
  // Every point claims the voxels whose centres lie within max_distance + half a diagonal of it,
  // so that a query within max_distance of its nearest point finds a claimed voxel.
  const double reach = max_distance + 0.5 * std::sqrt(3.0) * voxel_;
  const int r = static_cast<int>(std::ceil(reach / voxel_));
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    const Eigen::Vector3d g = (points.col(i) - origin_) / voxel_;
    const int64_t cx = static_cast<int64_t>(g.x()), cy = static_cast<int64_t>(g.y()),
                  cz = static_cast<int64_t>(g.z());
    for (int64_t z = std::max<int64_t>(0, cz - r); z <= std::min(nz_ - 1, cz + r); ++z)
      for (int64_t y = std::max<int64_t>(0, cy - r); y <= std::min(ny_ - 1, cy + r); ++y)
        for (int64_t x = std::max<int64_t>(0, cx - r); x <= std::min(nx_ - 1, cx + r); ++x) {
          const Eigen::Vector3d centre =
              origin_ + voxel_ * Eigen::Vector3d(x + 0.5, y + 0.5, z + 0.5);
          const float d = static_cast<float>((centre - points.col(i)).norm());
          const size_t k = static_cast<size_t>((z * ny_ + y) * nx_ + x);
          if (d <= reach && d < best[k]) best[k] = d, nearest_[k] = static_cast<int32_t>(i);
        }
  }
}

ModelLibrary::ModelLibrary(const std::vector<datasets::PreparedModel>& models, double spacing,
                           const std::vector<int>& obj_ids) {
  models_.resize(models.size());
  for (size_t i = 0; i < models.size(); ++i) {
    LibraryModel& m = models_[i];
    m.obj_id = i < obj_ids.size() ? obj_ids[i] : static_cast<int>(i) + 1;
    m.name = models[i].model.name;
    datasets::NodeParams p;
    p.spacing = spacing;
    m.samples = datasets::SampleSurfaceNodes(models[i].model.mesh, p);
    m.resting_poses = models[i].resting_poses;
    const auto& v = models[i].model.mesh.vertices;
    m.diameter = (v.rowwise().maxCoeff() - v.rowwise().minCoeff()).norm();
    m.grid = NearestGrid(m.samples.positions, 0.006);
    m.caster = std::make_unique<datasets::Raycaster>();
    m.caster->Add(models[i].model.mesh, core::Pose::Identity());
    m.caster->Commit();
  }
}

}  // namespace stablegrasp::registration
