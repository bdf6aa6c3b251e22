#pragma once
/// @file A product model as inference and the simulator both know it: its mesh and symmetries,
/// the model prepared once (centre of mass, resting poses), and the belt of the cell.

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "core/types.h"
#include "geometry/resting_poses.h"

namespace stablegrasp::geometry {

/// A model's symmetries in the BOP sense (models_info.json).
struct Symmetry {
  bool continuous_z{false};               ///< Rotation about the z axis through the origin.
  std::vector<Eigen::Matrix4d> discrete;  ///< Transforms (metres), identity excluded.
};

/// A named product model (metres, closed, resting frame as built).
struct ProductModel {
  std::string name;
  core::TriangleMesh mesh;
  Symmetry symmetry;
};

/// A bin (tote) on the belt: four walls standing on the belt around a region centred on the
/// cell's origin; its floor is the belt, so products in it rest on the cell's z = 0 plane.
struct Bin {
  double width{0.24};   ///< m, inside, along the belt (x).
  double depth{0.18};   ///< m, inside, across the belt (y).
  double height{0.08};  ///< m, of the walls above the belt.
  double wall{0.01};    ///< m, wall thickness.
};

/// The belt lies in the cell's z = 0 plane, centred on the origin, running along x.
struct Belt {
  double width{0.40};        ///< m, across (y).
  double length{1.20};       ///< m, along (x).
  double rail_height{0.03};  ///< m, side rails above the belt surface.
  double rail_width{0.02};   ///< m.
  double floor_depth{0.75};  ///< m, floor below the belt surface.
  std::optional<Bin> bin;    ///< A tote standing on the belt (piles), part of the cell.
};

/// A product model prepared once: mesh, centre of mass, resting poses (those equivalent under the
/// model's symmetry merged into one, with their summed probability).
struct PreparedModel {
  ProductModel model;
  Eigen::Vector3d center_of_mass{Eigen::Vector3d::Zero()};
  std::vector<RestingPose> resting_poses;
};
/// @throws core::InputError when a model has no stable resting pose (a flat or open mesh).
PreparedModel PrepareModel(ProductModel model);
}  // namespace stablegrasp::geometry
