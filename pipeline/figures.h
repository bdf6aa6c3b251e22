#pragma once
/// @file Report figures (OpenCV is confined to figures.cc).

#include <string>

#include "grasp/planner.h"

namespace stablegrasp::pipeline {

/// The paper's Fig. 5: top view against gravity with the object nodes, the centre of mass, the
/// initial random polygon (red), the final polygon (blue), its SSM circle and the projected
/// friction cones of the final contacts. Writes a PNG. @throws core::InputError if it cannot.
void DrawTopView(const grasp::GraspProblem& problem, const grasp::PlanResult& plan,
                 const std::string& png_path);

/// The paper's Fig. 6, as two projections of the primitive wrenches of the final grasp (forces
/// fx-fy and scaled torques tx-ty) with their convex hulls and the origin. Writes a PNG.
void DrawWrenchSpace(const grasp::GraspProblem& problem, const grasp::PlanResult& plan,
                     const std::string& png_path);

}  // namespace stablegrasp::pipeline
