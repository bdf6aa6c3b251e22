#pragma once
/// @file Parametric products: primitives, bottle closures and irregular "random products".
/// Every generator returns a closed, outward-oriented mesh in metres, centred on the z axis with
/// its base at z = 0 unless stated.

#include <cstdint>
#include <string>
#include <vector>

#include "core/types.h"

namespace stablegrasp::datasets {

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

/// A luxury bottle closure: a cap (round, or `facets` flat sides) with a chamfered top edge and a
/// decorative head on top. Sizes in metres.
struct ClosureParams {
  double diameter{0.030};
  double height{0.022};
  double chamfer{0.002};
  double head_diameter{0.018};
  double head_height{0.012};
  int facets{0};     ///< 0 for a round cap, else the number of flat sides (>= 5).
  int segments{72};  ///< Angular resolution of a round cap.
  int ribs{0};       ///< Vertical ribs (grooves) around the side; many shallow ones = knurled.
  double rib_depth{0.0006};  ///< m.
};
core::TriangleMesh MakeBottleClosure(const ClosureParams& params = {});

/// A non-convex prism of a random star-shaped outline about `size` (m) across.
core::TriangleMesh MakeIrregularExtrusion(uint64_t seed, double size = 0.04);
/// A random lumpy superquadric blob about `size` (m) across, resting with its base near z = 0.
core::TriangleMesh MakeSuperquadricBlob(uint64_t seed, double size = 0.04);

/// An L (`tee` false) or T bracket: a plate profile of the given arm length, width and thickness,
/// extruded by `depth` (m).
core::TriangleMesh MakeBracket(bool tee, double arm = 0.04, double thickness = 0.008,
                               double depth = 0.02);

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

/// Product sets for scene generation: "closures" (bottle closures of 20-60 mm: round, faceted,
/// ribbed, knurled, with heads), "random" (irregular extrusions, superquadric blobs, L and T
/// brackets) or "all". Deterministic. @throws core::InputError for an unknown set.
std::vector<ProductModel> ProductCatalogue(const std::string& set);

/// Names accepted by MakeBuiltinProduct().
std::vector<std::string> BuiltinProductNames();
/// One of BuiltinProductNames(): "closure", "faceted-closure", "irregular-1", "irregular-2",
/// "box", "cylinder", "sphere". @throws core::InputError for an unknown name.
core::TriangleMesh MakeBuiltinProduct(const std::string& name);

}  // namespace stablegrasp::datasets
