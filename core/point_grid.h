#pragma once
/// @file A uniform hash grid over 3-D points, for neighbours within one cell: shared by surface
/// resampling, the planner's nearby nodes and registration's nearest neighbours.

#include <cmath>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>

namespace stablegrasp::core {

/// Indices of points hashed into cubes of side `cell` (cell (i, j, k) spans origin + [i, i+1) cell
/// along x, and so on). The caller keeps the points; the grid keeps only their indices.
class PointGrid {
 public:
  explicit PointGrid(double cell, const Eigen::Vector3d& origin = Eigen::Vector3d::Zero())
      : cell_(cell), origin_(origin) {}

  void Insert(int index, const Eigen::Vector3d& p) { cells_[Key(Cell(p), 0, 0, 0)].push_back(index); }

  /// The hash of cell c (i, j, k), as the grid files a point in it.
  static int64_t CellKey(const Eigen::Array3i& c) { return Key(c, 0, 0, 0); }

  /// Calls visit(index) for every point in the 3 x 3 x 3 cells around q (all points within `cell`
  /// of q, and some farther) until visit returns false. Returns false if it was stopped.
  template <typename Visit>
  bool ForEachNear(const Eigen::Vector3d& q, Visit&& visit) const {
    const Eigen::Array3i c = Cell(q);
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = cells_.find(Key(c, dx, dy, dz));
          if (it == cells_.end()) continue;
          for (int i : it->second)
            if (!visit(i)) return false;
        }
    return true;
  }

 private:
  Eigen::Array3i Cell(const Eigen::Vector3d& p) const {
    return ((p - origin_) / cell_).array().floor().cast<int>();
  }
  static int64_t Key(const Eigen::Array3i& c, int dx, int dy, int dz) {
    return (static_cast<int64_t>(c.x() + dx) * 73856093) ^ (static_cast<int64_t>(c.y() + dy) * 19349663) ^
           (static_cast<int64_t>(c.z() + dz) * 83492791);
  }

  double cell_;
  Eigen::Vector3d origin_;
  std::unordered_map<int64_t, std::vector<int>> cells_;
};

}  // namespace stablegrasp::core
