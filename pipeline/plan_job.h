#pragma once
/// @file `stablegrasp plan`: from a CAD file (or a built-in product) to a verified grasp.

#include <optional>
#include <string>
#include <vector>

#include "geometry/mass_properties.h"
#include "datasets/mesh_io.h"
#include "geometry/mesh_topology.h"
#include "geometry/surface_nodes.h"
#include "grasp/planner.h"

namespace stablegrasp::pipeline {

struct PlanJobParams {
  std::string mesh_path;  ///< A CAD file, or empty when `product` names a built-in product.
  std::string product;    ///< One of simulation::BuiltinProductNames().
  datasets::LengthUnit unit{datasets::LengthUnit::kMillimetre};
  geometry::NodeParams nodes;
  grasp::GraspProblem problem;  ///< Everything but nodes, centre of mass and mass.
  std::optional<double> mass;   ///< kg; overrides the density.
  double density{1000.0};       ///< kg/m^3, used when no mass is given and the mesh is closed.
  grasp::PlannerParams planner;
};

struct PlanJobResult {
  core::TriangleMesh mesh;  ///< Metres, mesh-file frame, outward-oriented.
  geometry::MeshTopology topology;
  geometry::MassProperties mass_properties;
  std::string center_of_mass_source;  ///< "volume" (closed mesh) or "surface" (open mesh).
  grasp::GraspProblem problem;        ///< As planned: nodes, centre of mass, mass filled in.
  grasp::PlanResult plan;
  std::vector<std::string> warnings;  ///< Things a user should know (open mesh, ...).
};

/// Loads, checks and samples the mesh, then plans. @throws core::InputError on broken input.
PlanJobResult RunPlanJob(const PlanJobParams& params);

/// Builds the problem for `mesh` (metres) as RunPlanJob does, without planning.
PlanJobResult PreparePlanJob(core::TriangleMesh mesh, const PlanJobParams& params);

}  // namespace stablegrasp::pipeline
