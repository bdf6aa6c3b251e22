#pragma once
/// @file Report figures (OpenCV is confined to figures.cc).

#include <string>

#include <vector>

#include "core/camera.h"
#include "core/image.h"
#include "grasp/planner.h"

namespace stablegrasp::pipeline {

/// The paper's Fig. 5: top view against gravity with the object nodes, the centre of mass, the
/// initial random polygon (red), the final polygon (blue), its SSM circle and the projected
/// friction cones of the final contacts. Writes a PNG. @throws core::InputError if it cannot.
void DrawTopView(const grasp::GraspProblem& problem, const grasp::PlanResult& plan,
                 const std::string& png_path);

/// The paper's Fig. 4: the object's nodes, the initial (red) and final (blue) polygons, the
/// fingertips' approaches and the centre of mass in an oblique 3D view. Writes a PNG.
void Draw3DView(const grasp::GraspProblem& problem, const grasp::PlanResult& plan,
                const std::string& png_path);

/// The paper's Fig. 6, as two projections of the primitive wrenches of the final grasp (forces
/// fx-fy and scaled torques tx-ty) with their convex hulls and the origin. Writes a PNG.
void DrawWrenchSpace(const grasp::GraspProblem& problem, const grasp::PlanResult& plan,
                     const std::string& png_path);

/// One product in the scene overlay.
struct OverlayObject {
  std::string label;
  Eigen::Vector3d center_C{Eigen::Vector3d::Zero()};  ///< Centre of mass, cell frame.
  core::Points3 contacts_C;                            ///< Fingertip contacts, cell frame.
  bool grasped{false};
};

/// The scan's grey image with every product's contacts (blue when grasped, red otherwise), its
/// support polygon and label drawn through the camera at X_CK. Writes a PNG.
void DrawSceneOverlay(const core::GrayImage& gray, const core::CameraIntrinsics& camera,
                      const core::Pose& X_CK, const std::vector<OverlayObject>& objects,
                      const std::string& png_path);

}  // namespace stablegrasp::pipeline
