#include "pipeline/plan_job.h"

#include "core/error.h"
#include "simulation/products.h"

namespace stablegrasp::pipeline {

PlanJobResult PreparePlanJob(core::TriangleMesh mesh, const PlanJobParams& params) {
  PlanJobResult out;
  out.topology = geometry::CheckTopology(mesh);
  out.mesh = geometry::OrientOutward(std::move(mesh));
  out.mass_properties = geometry::ComputeMassProperties(out.mesh);
  const bool solid =
      out.topology.closed() && out.topology.oriented() && out.mass_properties.volume > 0;
  if (!solid) {
    out.warnings.push_back("mesh is not a closed oriented solid (" + out.topology.Describe() +
                           "): centre of mass taken as the surface centroid");
  }
  out.center_of_mass_source = solid ? "volume" : "surface";
  out.problem = params.problem;
  out.problem.nodes = geometry::SampleSurfaceNodes(out.mesh, params.nodes);
  out.problem.center_of_mass =
      solid ? out.mass_properties.center_of_mass : out.mass_properties.surface_centroid;
  if (params.mass) {
    core::ThrowInputErrorUnless(*params.mass > 0, "--mass must be positive");
    out.problem.mass = *params.mass;
  } else if (solid) {
    core::ThrowInputErrorUnless(params.density > 0, "--density must be positive");
    out.problem.mass = params.density * out.mass_properties.volume;
  } else {
    out.problem.mass = 0;
    out.warnings.push_back("mass unknown for an open mesh: pass --mass to get finger forces");
  }
  return out;
}

PlanJobResult RunPlanJob(const PlanJobParams& params) {
  core::ThrowInputErrorUnless(params.mesh_path.empty() != params.product.empty(),
                              "give exactly one of --mesh FILE or --product NAME");
  core::TriangleMesh mesh = params.product.empty()
                                ? datasets::LoadMesh(params.mesh_path, params.unit)
                                : simulation::MakeBuiltinProduct(params.product);
  PlanJobResult out = PreparePlanJob(std::move(mesh), params);
  out.plan = grasp::PlanGrasp(out.problem, params.planner);
  return out;
}

}  // namespace stablegrasp::pipeline
