#include "geometry/primitives.h"

#include <cmath>
#include <map>
#include <numbers>

#include "core/error.h"
#include "geometry/mass_properties.h"

namespace stablegrasp::geometry {
namespace {

constexpr double kPi = std::numbers::pi;

core::TriangleMesh Assemble(const std::vector<Eigen::Vector3d>& v,
                            const std::vector<Eigen::Vector3i>& f) {
  core::TriangleMesh m;
  m.vertices.resize(3, static_cast<Eigen::Index>(v.size()));
  for (size_t i = 0; i < v.size(); ++i) m.vertices.col(static_cast<Eigen::Index>(i)) = v[i];
  m.faces.resize(3, static_cast<Eigen::Index>(f.size()));
  for (size_t i = 0; i < f.size(); ++i) m.faces.col(static_cast<Eigen::Index>(i)) = f[i];
  return OrientOutward(std::move(m));
}

}  // namespace

core::TriangleMesh MakeBox(const Eigen::Vector3d& size) {
  std::vector<Eigen::Vector3d> v;
  for (int i = 0; i < 8; ++i)
    v.emplace_back((i & 1 ? 0.5 : -0.5) * size.x(), (i & 2 ? 0.5 : -0.5) * size.y(),
                   (i & 4 ? 0.5 : -0.5) * size.z());
  const std::vector<Eigen::Vector3i> f = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6},
                                          {0, 1, 4}, {1, 5, 4}, {2, 6, 3}, {3, 6, 7},
                                          {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  return Assemble(v, f);
}

core::TriangleMesh MakeRevolved(const std::vector<Eigen::Vector2d>& profile, int segments) {
  core::ThrowInputErrorUnless(
      profile.size() >= 3 && profile.front().x() == 0 && profile.back().x() == 0,
      "a revolved profile needs >= 3 points starting and ending on the axis");
  core::ThrowInputErrorUnless(segments >= 3, "a revolved profile needs >= 3 segments");
  std::vector<Eigen::Vector3d> v;
  std::vector<Eigen::Vector3i> f;
  // Ring k: vertex index of (profile point k, segment j).
  std::vector<int> ring_start;
  for (const auto& p : profile) {
    ring_start.push_back(static_cast<int>(v.size()));
    if (p.x() == 0) {
      v.emplace_back(0, 0, p.y());
    } else {
      for (int j = 0; j < segments; ++j) {
        const double a = 2 * kPi * j / segments;
        v.emplace_back(p.x() * std::cos(a), p.x() * std::sin(a), p.y());
      }
    }
  }
  auto at = [&](size_t k, int j) {
    return profile[k].x() == 0 ? ring_start[k] : ring_start[k] + (j % segments);
  };
  for (size_t k = 0; k + 1 < profile.size(); ++k) {
    for (int j = 0; j < segments; ++j) {
      const int a = at(k, j), b = at(k, j + 1), c = at(k + 1, j + 1), d = at(k + 1, j);
      if (a != b) f.emplace_back(a, b, c);
      if (c != d) f.emplace_back(a, c, d);
    }
  }
  return Assemble(v, f);
}

core::TriangleMesh MakeCylinder(double radius, double height, int segments) {
  return MakeRevolved({{0, 0}, {radius, 0}, {radius, height}, {0, height}}, segments);
}

core::TriangleMesh MakeIcosphere(double radius, int subdivisions) {
  const double t = (1 + std::sqrt(5.0)) / 2;
  std::vector<Eigen::Vector3d> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                                    {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                                    {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  std::vector<Eigen::Vector3i> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                    {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                    {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                    {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& p : v) p.normalize();
  for (int s = 0; s < subdivisions; ++s) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[static_cast<size_t>(a)] + v[static_cast<size_t>(b)]).normalized());
      return mid[key] = static_cast<int>(v.size()) - 1;
    };
    std::vector<Eigen::Vector3i> next;
    for (const auto& tri : f) {
      const int a = midpoint(tri[0], tri[1]), b = midpoint(tri[1], tri[2]),
                c = midpoint(tri[2], tri[0]);
      next.emplace_back(tri[0], a, c);
      next.emplace_back(tri[1], b, a);
      next.emplace_back(tri[2], c, b);
      next.emplace_back(a, b, c);
    }
    f = std::move(next);
  }
  for (auto& p : v) p *= radius;
  return Assemble(v, f);
}

core::TriangleMesh MakeExtrusion(const std::vector<Eigen::Vector2d>& polygon, double height,
                                 const Eigen::Vector2d& center) {
  const int n = static_cast<int>(polygon.size());
  core::ThrowInputErrorUnless(n >= 3 && height > 0,
                              "an extrusion needs >= 3 outline points and a positive height");
  std::vector<Eigen::Vector3d> v;
  for (const auto& p : polygon) v.emplace_back(p.x(), p.y(), 0);
  for (const auto& p : polygon) v.emplace_back(p.x(), p.y(), height);
  const int bottom = static_cast<int>(v.size());
  v.emplace_back(center.x(), center.y(), 0);
  v.emplace_back(center.x(), center.y(), height);
  std::vector<Eigen::Vector3i> f;
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    f.emplace_back(i, j, n + j);
    f.emplace_back(i, n + j, n + i);
    f.emplace_back(bottom, j, i);
    f.emplace_back(bottom + 1, n + i, n + j);
  }
  return Assemble(v, f);
}

core::TriangleMesh Translated(core::TriangleMesh m, const Eigen::Vector3d& t) {
  m.vertices.colwise() += t;
  return m;
}

std::vector<core::TriangleMesh> BeltMeshes(const Belt& b) {
  std::vector<core::TriangleMesh> out;
  const double thick = 0.01;
  out.push_back(Translated(MakeBox({6.0, 6.0, 0.02}), {0, 0, -b.floor_depth - 0.01}));  // floor
  out.push_back(
      Translated(MakeBox({b.length, b.width, thick}), {0, 0, -thick / 2}));  // belt top at z = 0
  for (const double side : {1.0, -1.0})
    out.push_back(
        Translated(MakeBox({b.length, b.rail_width, b.rail_height + thick}),
                   {0, side * (b.width + b.rail_width) / 2, (b.rail_height - thick) / 2}));
  if (b.bin)
    for (auto& wall : BinMeshes(*b.bin)) out.push_back(std::move(wall));
  return out;
}

std::vector<WallBox> BinWalls(const Bin& b) {
  std::vector<WallBox> out;
  const double h = b.height / 2, w = b.wall;
  for (const double side : {-1.0, 1.0}) {
    out.push_back({{w / 2, b.depth / 2 + w, h}, {side * (b.width + w) / 2, 0, h}});
    out.push_back({{b.width / 2, w / 2, h}, {0, side * (b.depth + w) / 2, h}});
  }
  return out;
}

std::vector<core::TriangleMesh> BinMeshes(const Bin& b) {
  std::vector<core::TriangleMesh> out;
  for (const WallBox& wall : BinWalls(b))
    out.push_back(Translated(MakeBox(2 * wall.half_extents), wall.center));
  return out;
}

}  // namespace stablegrasp::geometry
