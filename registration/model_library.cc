#include "registration/model_library.h"

#include <cmath>

#include "datasets/surface_nodes.h"

namespace stablegrasp::registration {

NearestGrid::NearestGrid(const core::Points3& points, double cell) : points_(&points), cell_(cell) {
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    const Eigen::Vector3d c = (points.col(i) / cell).array().floor();
    cells_[Key(static_cast<int>(c.x()), static_cast<int>(c.y()), static_cast<int>(c.z()))]
        .push_back(static_cast<int>(i));
  }
}

int64_t NearestGrid::Key(int x, int y, int z) const {
  return (static_cast<int64_t>(x) * 73856093) ^ (static_cast<int64_t>(y) * 19349663) ^
         (static_cast<int64_t>(z) * 83492791);
}

int NearestGrid::Nearest(const Eigen::Vector3d& q, double max_distance, double* d2_out) const {
  const Eigen::Vector3d c = (q / cell_).array().floor();
  const int cx = static_cast<int>(c.x()), cy = static_cast<int>(c.y()),
            cz = static_cast<int>(c.z());
  int best = -1;
  double best_d2 = max_distance * max_distance;
  for (int dx = -1; dx <= 1; ++dx)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dz = -1; dz <= 1; ++dz) {
        const auto it = cells_.find(Key(cx + dx, cy + dy, cz + dz));
        if (it == cells_.end()) continue;
        for (int i : it->second) {
          const double d2 = (points_->col(i) - q).squaredNorm();
          if (d2 < best_d2) best_d2 = d2, best = i;
        }
      }
  if (d2_out != nullptr) *d2_out = best_d2;
  return best;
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
    m.grid = NearestGrid(m.samples.positions, 0.004);
    m.caster = std::make_unique<datasets::Raycaster>();
    m.caster->Add(models[i].model.mesh, core::Pose::Identity());
    m.caster->Commit();
  }
}

}  // namespace stablegrasp::registration
