#pragma once
/// @file Parametric products: bottle closures and irregular "random products" (the primitives
/// they are built of are in geometry/primitives.h).
/// Every generator returns a closed, outward-oriented mesh in metres, centred on the z axis with
/// its base at z = 0 unless stated.

#include <cstdint>
#include <string>
#include <vector>

#include "core/types.h"
#include "geometry/model.h"

namespace stablegrasp::simulation {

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

/// Product sets for scene generation: "closures" (bottle closures of 20-60 mm: round, faceted,
/// ribbed, knurled, with heads), "random" (irregular extrusions, superquadric blobs, L and T
/// brackets) or "all". Deterministic. @throws core::InputError for an unknown set.
std::vector<geometry::ProductModel> ProductCatalogue(const std::string& set);

/// Names accepted by MakeBuiltinProduct().
std::vector<std::string> BuiltinProductNames();
/// One of BuiltinProductNames(): "closure", "faceted-closure", "irregular-1", "irregular-2",
/// "box", "cylinder", "sphere". @throws core::InputError for an unknown name.
core::TriangleMesh MakeBuiltinProduct(const std::string& name);

}  // namespace stablegrasp::simulation
