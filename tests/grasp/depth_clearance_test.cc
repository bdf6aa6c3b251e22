// The fingertips' paths against measured depth: a cube the model scene knows, and a foreign box
// (no model) standing 6 mm off its +x face, rendered into the "measured" depth only. A finger
// coming in on the +x face passes through the foreign box: blocked; one on the -x face: clear;
// without the box, or with the cube's model 0.5 mm off its measured place, both are clear.

#include "grasp/depth_clearance.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "simulation/products.h"
#include "geometry/primitives.h"

namespace stablegrasp::grasp {
namespace {

constexpr double kS = 0.04;

core::Pose At(double x, double y, double z) {
  core::Pose X = core::Pose::Identity();
  X.translation() = Eigen::Vector3d(x, y, z);
  return X;
}

/// A camera 0.6 m above the belt looking down (x right, y down in the image: turned about x).
core::Pose CameraAbove() {
  core::Pose X_CK = core::Pose::Identity();
  X_CK.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  X_CK.translation() = Eigen::Vector3d(0.01, 0.02, 0.6);
  return X_CK;
}

void AddCell(geometry::Raycaster& scene, const core::Pose& X_cube) {
  scene.Add(geometry::MakeBox({1.0, 1.0, 0.01}), At(0, 0, -0.005));
  scene.Add(geometry::MakeBox({kS, kS, kS}), X_cube);
}

core::DepthImage Measure(bool foreign, const core::CameraIntrinsics& k, const core::Pose& X_CK) {
  geometry::Raycaster truth;
  AddCell(truth, At(0, 0, kS / 2));
  if (foreign)  // 10 mm wide, 30 mm tall, 6 mm off the +x face
    truth.Add(geometry::MakeBox({0.01, 0.02, 0.03}), At(kS / 2 + 0.006 + 0.005, 0, 0.015));
  truth.Commit();
  return geometry::RenderView(truth, k, X_CK).depth;
}

core::SurfaceNodes SideContacts() {
  core::SurfaceNodes c;
  c.positions.resize(3, 2);
  c.normals.resize(3, 2);
  c.positions.col(0) = Eigen::Vector3d(kS / 2, 0, 0.02);
  c.normals.col(0) = Eigen::Vector3d::UnitX();
  c.positions.col(1) = Eigen::Vector3d(-kS / 2, 0, 0.02);
  c.normals.col(1) = -Eigen::Vector3d::UnitX();
  return c;
}

TEST(DepthClearance, AnUnmodelledObstacleBlocksOnlyThePathThroughIt) {
  const core::CameraIntrinsics k = core::CameraIntrinsics::Preset("640x480");
  const core::Pose X_CK = CameraAbove();
  geometry::Raycaster model;  // what the planner knows: belt and cube
  AddCell(model, At(0, 0, kS / 2));
  model.Commit();
  const core::SurfaceNodes contacts = SideContacts();
  const FingertipParams tip;
  const DepthClearance with = CheckDepthClearance(Measure(true, k, X_CK), k, X_CK, model,
                                                  contacts, contacts.normals, tip);
  EXPECT_GT(with.blocked_samples[0], 20);
  EXPECT_EQ(with.blocked_samples[1], 0);
  EXPECT_EQ(with.first_blocked(), 0);
  EXPECT_GT(with.samples, 300);
  const DepthClearance without = CheckDepthClearance(Measure(false, k, X_CK), k, X_CK, model,
                                                     contacts, contacts.normals, tip);
  EXPECT_TRUE(without.clear()) << without.blocked_samples[0] << " " << without.blocked_samples[1];
  // The model 0.5 mm off where the cube was measured: its silhouette's edge is not an obstacle.
  geometry::Raycaster off;
  AddCell(off, At(0.0005, -0.0005, kS / 2));
  off.Commit();
  EXPECT_TRUE(CheckDepthClearance(Measure(false, k, X_CK), k, X_CK, off, contacts,
                                  contacts.normals, tip)
                  .clear());
}

TEST(DepthClearance, RejectsADepthImageOfAnotherSize) {
  const core::CameraIntrinsics k = core::CameraIntrinsics::Preset("640x480");
  geometry::Raycaster model;
  AddCell(model, At(0, 0, kS / 2));
  model.Commit();
  const core::SurfaceNodes contacts = SideContacts();
  EXPECT_THROW(CheckDepthClearance(core::DepthImage(320, 240), k, CameraAbove(), model, contacts,
                                   contacts.normals, FingertipParams{}),
               core::InputError);
}

}  // namespace
}  // namespace stablegrasp::grasp
