#include "registration/model_library.h"

#include <cmath>

#include "datasets/surface_nodes.h"

namespace stablegrasp::registration {

NearestGrid::NearestGrid(const core::Points3& points, double cell) : points_(&points), grid_(cell) {
  for (Eigen::Index i = 0; i < points.cols(); ++i) grid_.Insert(static_cast<int>(i), points.col(i));
}

int NearestGrid::Nearest(const Eigen::Vector3d& q, double max_distance, double* d2_out) const {
  int best = -1;
  double best_d2 = max_distance * max_distance;
  grid_.ForEachNear(q, [&](int i) {
    const double d2 = (points_->col(i) - q).squaredNorm();
    if (d2 < best_d2) best_d2 = d2, best = i;
    return true;
  });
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
