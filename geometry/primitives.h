#pragma once
/// @file Closed, outward-oriented primitive meshes in metres (boxes, cylinders, spheres, surfaces
/// of revolution, prisms), centred on the z axis with the base at z = 0 unless stated, and the
/// conveyor's belt as meshes.

#include <vector>

#include "core/types.h"
#include "geometry/model.h"

namespace stablegrasp::geometry {

/// Axis-aligned box centred at the origin with edge lengths `size` (m).
core::TriangleMesh MakeBox(const Eigen::Vector3d& size);
/// Cylinder of `radius` around z, from z = 0 to `height`, `segments` around.
core::TriangleMesh MakeCylinder(double radius, double height, int segments = 64);
/// Geodesic sphere centred at the origin (`subdivisions` of an icosahedron).
core::TriangleMesh MakeIcosphere(double radius, int subdivisions = 3);
/// Surface of revolution about z of a profile of (r, z) points that starts and ends on the axis
/// (r = 0), ordered from bottom to top.
/// @throws core::InputError for a profile that does not start and end on the axis.
core::TriangleMesh MakeRevolved(const std::vector<Eigen::Vector2d>& profile, int segments);
/// Prism of a counter-clockwise simple polygon that is star-shaped about `center`, from z = 0 to
/// `height`.
core::TriangleMesh MakeExtrusion(const std::vector<Eigen::Vector2d>& polygon, double height,
                                 const Eigen::Vector2d& center = Eigen::Vector2d::Zero());

/// `mesh` moved by `t` (m).
core::TriangleMesh Translated(core::TriangleMesh mesh, const Eigen::Vector3d& t);

/// The belt, rails and floor as meshes in the cell frame, then the bin's walls when the belt has
/// one (RenderScene's geometry ids before the products').
std::vector<core::TriangleMesh> BeltMeshes(const Belt& belt);
/// A bin's walls as boxes: half extents and centre in the cell frame, standing on z = 0, in the
/// order -x, -y, +x, +y (the end walls span the outer depth, the side walls fit between them).
struct WallBox {
  Eigen::Vector3d half_extents;
  Eigen::Vector3d center;
};
std::vector<WallBox> BinWalls(const Bin& bin);
/// BinWalls as meshes.
std::vector<core::TriangleMesh> BinMeshes(const Bin& bin);

}  // namespace stablegrasp::geometry
