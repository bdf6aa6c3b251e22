#include "geometry/mesh_topology.h"

#include <algorithm>
#include <cstdint>
#include <vector>

namespace stablegrasp::geometry {

std::string MeshTopology::Describe() const {
  std::string s;
  auto add = [&s](const std::string& part) { s += (s.empty() ? "" : ", ") + part; };
  if (closed() && oriented()) return "closed, manifold, oriented";
  if (boundary_edges > 0) add("open: " + std::to_string(boundary_edges) + " boundary edges");
  if (nonmanifold_edges > 0)
    add("non-manifold: " + std::to_string(nonmanifold_edges) + " edges in 3+ faces");
  if (misoriented_edges > 0)
    add("inconsistent orientation: " + std::to_string(misoriented_edges) + " edges");
  return s;
}

MeshTopology CheckTopology(const core::TriangleMesh& mesh) {
  MeshTopology t;
  t.vertices = static_cast<int>(mesh.vertices.cols());
  t.faces = static_cast<int>(mesh.faces.cols());
  // Each directed half-edge as (min, max, direction flag).
  struct HalfEdge {
    int64_t key;
    bool forward;
    bool operator<(const HalfEdge& o) const { return key < o.key; }
  };
  std::vector<HalfEdge> half;
  half.reserve(3 * static_cast<size_t>(t.faces));
  std::vector<char> used(static_cast<size_t>(t.vertices), 0);
  for (int f = 0; f < t.faces; ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = mesh.faces(k, f);
      const int b = mesh.faces((k + 1) % 3, f);
      used[static_cast<size_t>(a)] = 1;
      const int lo = std::min(a, b), hi = std::max(a, b);
      half.push_back({(static_cast<int64_t>(lo) << 32) | hi, a < b});
    }
  }
  std::sort(half.begin(), half.end());
  for (size_t i = 0; i < half.size();) {
    size_t j = i;
    int forward = 0;
    while (j < half.size() && half[j].key == half[i].key) forward += half[j++].forward ? 1 : 0;
    const size_t count = j - i;
    ++t.edges;
    if (count == 1)
      ++t.boundary_edges;
    else if (count > 2)
      ++t.nonmanifold_edges;
    else if (forward != 1)
      ++t.misoriented_edges;
    i = j;
  }
  t.unreferenced_vertices = static_cast<int>(std::count(used.begin(), used.end(), 0));
  return t;
}

}  // namespace stablegrasp::geometry
