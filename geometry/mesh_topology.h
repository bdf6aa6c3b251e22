#pragma once
/// @file Topology checks of a triangle mesh: is it closed, manifold and consistently oriented?

#include <string>

#include "core/types.h"

namespace stablegrasp::geometry {

/// Edge counts of a triangle mesh. A closed, oriented 2-manifold has every undirected edge in
/// exactly two faces, traversed once in each direction.
struct MeshTopology {
  int vertices{0};
  int faces{0};
  int edges{0};              ///< Distinct undirected edges.
  int boundary_edges{0};     ///< Edges in one face only (holes).
  int nonmanifold_edges{0};  ///< Edges in three or more faces.
  int misoriented_edges{0};  ///< Two-face edges traversed twice in the same direction.
  int unreferenced_vertices{0};
  bool closed() const { return boundary_edges == 0 && nonmanifold_edges == 0; }
  bool manifold() const { return nonmanifold_edges == 0; }
  bool oriented() const { return misoriented_edges == 0; }
  /// One line for users, e.g. "closed, manifold, oriented" or "open: 12 boundary edges".
  std::string Describe() const;
};

/// Counts edges by incidence. O(F log F).
MeshTopology CheckTopology(const core::TriangleMesh& mesh);

}  // namespace stablegrasp::geometry
