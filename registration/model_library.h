#pragma once
/// @file Models prepared for registration: surface samples with normals, resting poses and a
/// nearest-neighbour grid, built once per model set.

#include <memory>
#include <string>
#include <vector>

#include "core/point_grid.h"
#include "core/types.h"
#include "datasets/raycaster.h"
#include "datasets/scene.h"

namespace stablegrasp::registration {

/// Nearest neighbour among points by a uniform hash grid (exact within `max_distance`).
class NearestGrid {
 public:
  NearestGrid() = default;
  /// Keeps a pointer to `points`, which must outlive the grid.
  NearestGrid(const core::Points3& points, double cell);
  /// Index of the nearest point within `max_distance` (<= cell), or -1; squared distance out.
  int Nearest(const Eigen::Vector3d& q, double max_distance, double* squared_distance) const;

 private:
  const core::Points3* points_{nullptr};
  core::PointGrid grid_{1.0};
};

struct LibraryModel {
  int obj_id{0};  ///< BOP id (index + 1).
  std::string name;
  core::SurfaceNodes samples;  ///< Object frame, m.
  std::vector<datasets::RestingPose> resting_poses;
  double diameter{0};  ///< m, bounding-box diagonal (an upper bound of the BOP diameter).
  NearestGrid grid;
  std::unique_ptr<datasets::Raycaster>
      caster;  ///< The mesh in its own frame, for verification renders.
};

class ModelLibrary {
 public:
  /// Samples every model at `spacing` (m); `obj_ids` (default 1, 2, ...) name them.
  explicit ModelLibrary(const std::vector<datasets::PreparedModel>& models, double spacing = 0.0015,
                        const std::vector<int>& obj_ids = {});
  ModelLibrary(const ModelLibrary&) = delete;
  ModelLibrary& operator=(const ModelLibrary&) = delete;
  int size() const { return static_cast<int>(models_.size()); }
  const LibraryModel& model(int i) const { return models_[static_cast<size_t>(i)]; }

 private:
  std::vector<LibraryModel> models_;
};

}  // namespace stablegrasp::registration
