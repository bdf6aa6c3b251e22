#pragma once
// CAD-like parts that are not the catalogue's, for the planner's optimum (issue #13): gears with
// teeth, L, T and cross profiles, a flanged hub, a knob, a cup-like pipe, a lumpy blob, an
// irregular prism; 50-60 mm, some turned so that gravity is not along their axis. Their
// mesh-vertex node sets are small enough for the exhaustive oracle.

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "simulation/products.h"
#include "pipeline/plan_job.h"
#include "geometry/primitives.h"

namespace stablegrasp::testing {

struct TestMesh {
  std::string name;
  core::TriangleMesh mesh;  ///< m
};

/// A gear outline: `teeth` trapezoidal teeth between radii `root` and `tip` (m).
inline std::vector<Eigen::Vector2d> GearOutline(int teeth, double root, double tip) {
  std::vector<Eigen::Vector2d> out;
  for (int k = 0; k < teeth; ++k) {
    const double a = 2 * std::numbers::pi * k / teeth, step = 2 * std::numbers::pi / teeth;
    for (const auto& [da, r] : {std::pair{0.0, root}, std::pair{0.15, tip}, std::pair{0.45, tip},
                                std::pair{0.6, root}}) {
      out.emplace_back(r * std::cos(a + da * step), r * std::sin(a + da * step));
    }
  }
  return out;
}

/// Turns a mesh about x by `angle` (rad).
inline core::TriangleMesh TurnedAboutX(core::TriangleMesh m, double angle) {
  m.vertices = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitX()).toRotationMatrix() * m.vertices;
  return m;
}

inline std::vector<TestMesh> OptimumTestMeshes() {
  using geometry::MakeExtrusion;
  using geometry::MakeRevolved;
  std::vector<TestMesh> out;
  out.push_back({"gear-10", MakeExtrusion(GearOutline(10, 0.022, 0.028), 0.012)});
  out.push_back({"gear-7-thick", MakeExtrusion(GearOutline(7, 0.018, 0.027), 0.03)});
  out.push_back({"l-profile", MakeExtrusion({{0, 0}, {0.055, 0}, {0.055, 0.01}, {0.012, 0.01},
                                             {0.012, 0.045}, {0, 0.045}},
                                            0.025, {0.006, 0.005})});
  out.push_back({"t-profile-on-side",
                 TurnedAboutX(MakeExtrusion({{-0.005, 0}, {0.005, 0}, {0.005, 0.04},
                                             {0.028, 0.04}, {0.028, 0.05}, {-0.028, 0.05},
                                             {-0.028, 0.04}, {-0.005, 0.04}},
                                            0.02, {0, 0.045}),
                              std::numbers::pi / 2)});
  out.push_back({"cross", MakeExtrusion({{0.008, 0.008}, {0.028, 0.006}, {0.028, -0.006},
                                         {0.008, -0.008}, {0.006, -0.028}, {-0.006, -0.028},
                                         {-0.008, -0.008}, {-0.028, -0.006}, {-0.028, 0.006},
                                         {-0.008, 0.008}, {-0.006, 0.028}, {0.006, 0.028}},
                                        0.015)});
  out.push_back({"flanged-hub", MakeRevolved({{0, 0}, {0.029, 0}, {0.029, 0.006}, {0.012, 0.008},
                                              {0.012, 0.03}, {0, 0.03}},
                                             18)});
  out.push_back({"knob", MakeRevolved({{0, 0}, {0.01, 0}, {0.008, 0.015}, {0.024, 0.025},
                                       {0.026, 0.035}, {0.018, 0.045}, {0, 0.048}},
                                      14)});
  out.push_back({"pipe-on-side",
                 TurnedAboutX(MakeRevolved({{0, 0}, {0.015, 0}, {0.015, 0.055}, {0.011, 0.055},
                                            {0.011, 0.004}, {0, 0.004}},
                                           16),
                              std::numbers::pi / 2)});
  out.push_back({"blob", simulation::MakeSuperquadricBlob(77, 0.055)});
  out.push_back({"irregular-prism", simulation::MakeIrregularExtrusion(99, 0.055)});
  return out;
}

/// The planning problem of `mesh` on its vertices (plan's defaults otherwise), with at most
/// `max_nodes` of them (every k-th) so that the exhaustive search stays small.
inline grasp::GraspProblem VertexProblem(const core::TriangleMesh& mesh, int fingers,
                                         int max_nodes) {
  pipeline::PlanJobParams params;
  params.nodes.mode = geometry::NodeMode::kVertices;
  grasp::GraspProblem p = pipeline::PreparePlanJob(mesh, params).problem;
  const Eigen::Index n = p.nodes.positions.cols();
  if (n > max_nodes) {
    const Eigen::Index k = (n + max_nodes - 1) / max_nodes;
    std::vector<Eigen::Index> keep;
    for (Eigen::Index i = 0; i < n; i += k) keep.push_back(i);
    p.nodes.positions = core::Points3(p.nodes.positions(Eigen::all, keep));
    p.nodes.normals = core::Points3(p.nodes.normals(Eigen::all, keep));
  }
  p.fingers = fingers;
  return p;
}

}  // namespace stablegrasp::testing
