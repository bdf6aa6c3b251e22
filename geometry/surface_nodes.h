#pragma once
/// @file Surface nodes with outward normals: the paper's FEM surface nodes.

#include <cstdint>

#include "core/types.h"

namespace stablegrasp::geometry {

/// How the nodes are placed on the surface.
enum class NodeMode {
  kVertices,  ///< The mesh vertices, with area-weighted normals of their faces.
  kResample,  ///< Poisson-disk samples: no two closer than `spacing`, normals of their faces.
};

struct NodeParams {
  NodeMode mode{NodeMode::kResample};
  double spacing{0.0015};  ///< m, minimum distance between resampled nodes.
  uint64_t seed{1};        ///< Seed of the resampling.
  int max_nodes{200000};   ///< Refuse a spacing that would give more nodes than this.
};

/// Samples nodes on `mesh` (metres, outward faces).
/// @throws core::InputError for a non-positive spacing or one that would exceed max_nodes.
core::SurfaceNodes SampleSurfaceNodes(const core::TriangleMesh& mesh,
                                      const NodeParams& params = {});

}  // namespace stablegrasp::geometry
