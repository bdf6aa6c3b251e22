#include "geometry/surface_nodes.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>
#include <vector>

#include "core/error.h"
#include "core/point_grid.h"
#include "core/random.h"

namespace stablegrasp::geometry {
namespace {

core::SurfaceNodes VertexNodes(const core::TriangleMesh& mesh) {
  const auto nv = mesh.vertices.cols();
  core::Points3 normals = core::Points3::Zero(3, nv);
  for (Eigen::Index f = 0; f < mesh.faces.cols(); ++f) {
    const Eigen::Vector3d a = mesh.vertices.col(mesh.faces(0, f));
    const Eigen::Vector3d n = (mesh.vertices.col(mesh.faces(1, f)) - a)
                                  .cross(mesh.vertices.col(mesh.faces(2, f)) - a);  // 2 * area
    for (int k = 0; k < 3; ++k) normals.col(mesh.faces(k, f)) += n;
  }
  core::SurfaceNodes nodes;
  std::vector<Eigen::Index> keep;
  for (Eigen::Index v = 0; v < nv; ++v)
    if (normals.col(v).norm() > 0) keep.push_back(v);
  nodes.positions.resize(3, static_cast<Eigen::Index>(keep.size()));
  nodes.normals.resize(3, static_cast<Eigen::Index>(keep.size()));
  for (size_t i = 0; i < keep.size(); ++i) {
    const auto c = static_cast<Eigen::Index>(i);
    nodes.positions.col(c) = mesh.vertices.col(keep[i]);
    nodes.normals.col(c) = normals.col(keep[i]).normalized();
  }
  return nodes;
}

core::SurfaceNodes PoissonNodes(const core::TriangleMesh& mesh, const NodeParams& p) {
  const auto nf = mesh.faces.cols();
  std::vector<double> cumulative(static_cast<size_t>(nf));
  double total = 0;
  for (Eigen::Index f = 0; f < nf; ++f) {
    const Eigen::Vector3d a = mesh.vertices.col(mesh.faces(0, f));
    total += 0.5 * (mesh.vertices.col(mesh.faces(1, f)) - a)
                       .cross(mesh.vertices.col(mesh.faces(2, f)) - a)
                       .norm();
    cumulative[static_cast<size_t>(f)] = total;
  }
  // Dense hexagonal packing holds area / (sqrt(3)/2 s^2) discs; dart throwing reaches ~70% of it.
  const double expected = total / (0.866 * p.spacing * p.spacing);
  if (expected > 1.3 * p.max_nodes) {
    std::ostringstream msg;
    msg << "node spacing " << p.spacing << " m on a surface of " << total
        << " m^2 would give about " << static_cast<long>(expected) << " nodes (limit "
        << p.max_nodes << "): use a larger --spacing";
    throw core::InputError(msg.str());
  }
  const long candidates = std::max(64L, static_cast<long>(std::ceil(6.0 * expected)));
  core::Rng rng(p.seed);
  const double r2 = p.spacing * p.spacing;
  core::PointGrid grid(p.spacing);
  std::vector<Eigen::Vector3d> pos, nrm;
  for (long i = 0; i < candidates; ++i) {
    const double t = rng.Uniform() * total;
    const auto f = static_cast<Eigen::Index>(std::min<size_t>(
        std::upper_bound(cumulative.begin(), cumulative.end(), t) - cumulative.begin(),
        cumulative.size() - 1));
    double u = rng.Uniform(), v = rng.Uniform();
    if (u + v > 1) u = 1 - u, v = 1 - v;
    const Eigen::Vector3d a = mesh.vertices.col(mesh.faces(0, f));
    const Eigen::Vector3d e1 = mesh.vertices.col(mesh.faces(1, f)) - a;
    const Eigen::Vector3d e2 = mesh.vertices.col(mesh.faces(2, f)) - a;
    const Eigen::Vector3d x = a + u * e1 + v * e2;
    const bool free = grid.ForEachNear(
        x, [&](int j) { return (pos[static_cast<size_t>(j)] - x).squaredNorm() >= r2; });
    if (!free) continue;
    const Eigen::Vector3d n = e1.cross(e2);
    if (n.norm() == 0) continue;
    grid.Insert(static_cast<int>(pos.size()), x);
    pos.push_back(x);
    nrm.push_back(n.normalized());
  }
  core::SurfaceNodes nodes;
  nodes.positions.resize(3, static_cast<Eigen::Index>(pos.size()));
  nodes.normals.resize(3, static_cast<Eigen::Index>(pos.size()));
  for (size_t i = 0; i < pos.size(); ++i) {
    nodes.positions.col(static_cast<Eigen::Index>(i)) = pos[i];
    nodes.normals.col(static_cast<Eigen::Index>(i)) = nrm[i];
  }
  return nodes;
}

}  // namespace

core::SurfaceNodes SampleSurfaceNodes(const core::TriangleMesh& mesh, const NodeParams& params) {
  if (params.mode == NodeMode::kVertices) return VertexNodes(mesh);
  core::ThrowInputErrorUnless(
      std::isfinite(params.spacing) && params.spacing > 0,
      "node spacing must be positive, got " + std::to_string(params.spacing));
  return PoissonNodes(mesh, params);
}

}  // namespace stablegrasp::geometry
