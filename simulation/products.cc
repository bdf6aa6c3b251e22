#include "simulation/products.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>

#include "core/error.h"
#include "core/random.h"
#include "geometry/mass_properties.h"
#include "geometry/primitives.h"

namespace stablegrasp::simulation {

using geometry::MakeBox;
using geometry::MakeCylinder;
using geometry::MakeIcosphere;
using geometry::OrientOutward;
using geometry::MakeExtrusion;
using geometry::MakeRevolved;
using geometry::ProductModel;
using geometry::Symmetry;

namespace {

constexpr double kPi = std::numbers::pi;

}  // namespace

core::TriangleMesh MakeBottleClosure(const ClosureParams& p) {
  const double r = p.diameter / 2, hr = p.head_diameter / 2, h = p.height, c = p.chamfer;
  core::ThrowInputErrorUnless(
      r > 0 && h > 0 && hr > 0 && hr < r - c && c >= 0 && p.head_height >= 0,
      "bottle closure: need diameter > head diameter + 2 chamfer > 0");
  std::vector<Eigen::Vector2d> profile = {{0, 0}, {r, 0}, {r, h - c}, {r - c, h}, {hr, h}};
  if (p.head_height > 0) {
    profile.push_back({hr, h + 0.7 * p.head_height});
    profile.push_back({0.75 * hr, h + p.head_height});
  }
  profile.push_back({0, h + p.head_height});
  if (p.facets != 0) {
    core::ThrowInputErrorUnless(p.facets >= 5, "a faceted closure needs >= 5 facets");
    // Revolving with `facets` segments gives flat sides (and a faceted head to match).
    return MakeRevolved(profile, p.facets);
  }
  if (p.ribs == 0) return MakeRevolved(profile, p.segments);
  // Ribbed side: split the side into bands and cut grooves by modulating the radius with angle.
  core::ThrowInputErrorUnless(p.rib_depth > 0 && p.rib_depth < 0.3 * r,
                              "rib depth must be in (0, 0.3 radius)");
  const int segments = std::max(p.segments, 6 * p.ribs);
  core::TriangleMesh m = MakeRevolved(profile, segments);
  for (Eigen::Index i = 0; i < m.vertices.cols(); ++i) {
    Eigen::Vector3d x = m.vertices.col(i);
    const double radius = x.head<2>().norm();
    if (std::abs(radius - r) > 1e-9 || x.z() > h - c + 1e-9) continue;  // only the outer side
    const double a = std::atan2(x.y(), x.x());
    const double groove = 0.5 - 0.5 * std::cos(p.ribs * a);  // 0 on a rib, 1 in a groove
    m.vertices.col(i).head<2>() *= (r - p.rib_depth * groove) / r;
  }
  return m;
}

core::TriangleMesh MakeBracket(bool tee, double arm, double t, double depth) {
  std::vector<Eigen::Vector2d> outline;
  Eigen::Vector2d center;
  if (!tee) {  // L: vertical arm on the left, horizontal at the bottom; star-shaped about the
               // corner
    outline = {{0, 0}, {arm, 0}, {arm, t}, {t, t}, {t, arm}, {0, arm}};
    center = {t / 2, t / 2};
  } else {  // T: a bar on top of a stem
    const double w = arm / 2;
    outline = {{-t / 2, 0}, {t / 2, 0}, {t / 2, arm - t}, {w, arm - t},
               {w, arm},    {-w, arm},  {-w, arm - t},    {-t / 2, arm - t}};
    center = {0, arm - t / 2};
  }
  return MakeExtrusion(outline, depth, center);
}

std::vector<ProductModel> ProductCatalogue(const std::string& set) {
  core::ThrowInputErrorUnless(set == "closures" || set == "random" || set == "all",
                              "unknown product set '" + set + "': use closures, random or all");
  std::vector<ProductModel> out;
  auto rotation_z = [](double angle) {
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    m.topLeftCorner<3, 3>() = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    return m;
  };
  auto discrete_z = [&](int n) {
    Symmetry s;
    for (int k = 1; k < n; ++k) s.discrete.push_back(rotation_z(2 * kPi * k / n));
    return s;
  };
  if (set != "random") {
    ClosureParams round;  // 30 mm cap, 18 mm head
    out.push_back({"closure-round-30", MakeBottleClosure(round), Symmetry{true, {}}});
    ClosureParams small;
    small.diameter = 0.022, small.height = 0.016, small.head_diameter = 0.012,
    small.head_height = 0.006, small.chamfer = 0.0015;
    out.push_back({"closure-round-22", MakeBottleClosure(small), Symmetry{true, {}}});
    ClosureParams tall;
    tall.diameter = 0.045, tall.height = 0.028, tall.head_diameter = 0.030,
    tall.head_height = 0.030;
    out.push_back({"closure-tall-head-45", MakeBottleClosure(tall), Symmetry{true, {}}});
    ClosureParams faceted;
    faceted.diameter = 0.036, faceted.facets = 8;
    out.push_back({"closure-faceted-36", MakeBottleClosure(faceted), discrete_z(8)});
    ClosureParams ribbed;
    ribbed.diameter = 0.052, ribbed.height = 0.030, ribbed.head_diameter = 0.026,
    ribbed.head_height = 0.010, ribbed.ribs = 24;
    ribbed.rib_depth = 0.0012;
    out.push_back({"closure-ribbed-52", MakeBottleClosure(ribbed), discrete_z(24)});
    ClosureParams knurled;
    knurled.diameter = 0.060, knurled.height = 0.025, knurled.head_diameter = 0.040,
    knurled.head_height = 0.004, knurled.ribs = 60;  // a low top: which way up it lies shows
    knurled.rib_depth = 0.0005;
    out.push_back({"closure-knurled-60", MakeBottleClosure(knurled), discrete_z(60)});
  }
  if (set != "closures") {
    out.push_back({"extrusion-a", MakeIrregularExtrusion(11), {}});
    out.push_back({"extrusion-b", MakeIrregularExtrusion(21, 0.05), {}});
    out.push_back({"blob-a", MakeSuperquadricBlob(12), {}});
    out.push_back({"blob-b", MakeSuperquadricBlob(22, 0.035), {}});
    // A bracket is an extruded outline with a mirror line, so turning it over about that line
    // (half a turn, through mid-depth) maps it onto itself: x <-> y for the L, x -> -x for the T.
    auto turn_over = [](core::TriangleMesh mesh, const Eigen::Matrix3d& R) {
      const double depth = mesh.vertices.row(2).maxCoeff();
      Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
      T.topLeftCorner<3, 3>() = R;
      T(2, 3) = depth;
      return std::pair{std::move(mesh), Symmetry{false, {T}}};
    };
    Eigen::Matrix3d swap_xy;
    swap_xy << 0, 1, 0, 1, 0, 0, 0, 0, -1;
    auto [l_mesh, l_sym] = turn_over(MakeBracket(false), swap_xy);
    out.push_back({"bracket-l", std::move(l_mesh), std::move(l_sym)});
    auto [t_mesh, t_sym] = turn_over(MakeBracket(true), Eigen::Vector3d(-1, 1, -1).asDiagonal());
    out.push_back({"bracket-t", std::move(t_mesh), std::move(t_sym)});
  }
  return out;
}

core::TriangleMesh MakeIrregularExtrusion(uint64_t seed, double size) {
  core::Rng rng(seed);
  const int n = 9 + rng.Index(6);
  std::vector<Eigen::Vector2d> outline;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * kPi * (i + rng.Uniform(-0.3, 0.3)) / n;
    const double radius =
        0.5 * size * (i % 2 == 0 ? rng.Uniform(0.75, 1.0) : rng.Uniform(0.35, 0.7));
    outline.emplace_back(radius * std::cos(a), radius * std::sin(a));
  }
  return MakeExtrusion(outline, size * rng.Uniform(0.35, 0.6));
}

core::TriangleMesh MakeSuperquadricBlob(uint64_t seed, double size) {
  core::Rng rng(seed);
  core::TriangleMesh m = MakeIcosphere(1.0, 4);
  const double e = rng.Uniform(0.5, 1.4);  // superquadric exponent
  // Drawn last axis first, as GCC evaluated the constructor's arguments when this was one
  // expression (an order C++ leaves open), so the products stay as they were.
  const double axis_z = rng.Uniform(0.35, 0.55), axis_y = rng.Uniform(0.5, 0.8);
  const Eigen::Vector3d axes(rng.Uniform(0.7, 1.0), axis_y, axis_z);
  Eigen::Vector3d bumps[3];
  double phase[3];
  for (int k = 0; k < 3; ++k) {
    const double bz = rng.Normal(), by = rng.Normal();  // (likewise)
    bumps[k] = Eigen::Vector3d(rng.Normal(), by, bz).normalized() * (2 + k);
    phase[k] = rng.Uniform(0, 2 * kPi);
  }
  for (Eigen::Index i = 0; i < m.vertices.cols(); ++i) {
    const Eigen::Vector3d d = m.vertices.col(i);
    // Superquadric radius along d: (|x|^(2/e) + |y|^(2/e) + |z|^(2/e))^(-e/2) with scaled axes.
    double s = 0;
    for (int k = 0; k < 3; ++k) s += std::pow(std::abs(d[k]) / axes[k], 2.0 / e);
    double radius = std::pow(s, -e / 2);
    for (int k = 0; k < 3; ++k) radius *= 1 + 0.06 * std::sin(bumps[k].dot(d) + phase[k]);
    m.vertices.col(i) = 0.5 * size * radius * d;
  }
  const double zmin = m.vertices.row(2).minCoeff();
  m.vertices.row(2).array() -= zmin;
  return OrientOutward(std::move(m));
}

std::vector<std::string> BuiltinProductNames() {
  return {"closure", "faceted-closure", "irregular-1", "irregular-2", "box", "cylinder", "sphere"};
}

core::TriangleMesh MakeBuiltinProduct(const std::string& name) {
  if (name == "closure") return MakeBottleClosure();
  if (name == "faceted-closure") {
    ClosureParams p;
    p.facets = 8;
    return MakeBottleClosure(p);
  }
  if (name == "irregular-1") return MakeIrregularExtrusion(11);
  if (name == "irregular-2") return MakeSuperquadricBlob(12);
  if (name == "box") return MakeBox({0.04, 0.03, 0.02});
  if (name == "cylinder") return MakeCylinder(0.015, 0.03);
  if (name == "sphere") return MakeIcosphere(0.02, 3);
  std::string names;
  for (const auto& n : BuiltinProductNames()) names += (names.empty() ? "" : ", ") + n;
  throw core::InputError("unknown product '" + name + "': choose one of " + names);
}

}  // namespace stablegrasp::simulation
