// The pose errors every recall and gate rests on (ComparePoses: rotation, translation, ADD,
// ADD-S, MSSD, symmetries) against known transforms of simple point sets.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <numbers>

#include "evaluation/pose_errors.h"

namespace stablegrasp::evaluation {
namespace {

constexpr double kDeg = std::numbers::pi / 180;

core::Pose Rotation(double deg, const Eigen::Vector3d& axis) {
  core::Pose X = core::Pose::Identity();
  X.linear() = Eigen::AngleAxisd(deg * kDeg, axis.normalized()).toRotationMatrix();
  return X;
}

/// Four points on the x and y axes, `a` from the origin: a square seen from above.
core::Points3 Cross(double a) {
  core::Points3 p(3, 4);
  p << a, -a, 0, 0,  //
      0, 0, a, -a,   //
      0, 0, 0, 0;
  return p;
}

core::Pose Truth() {
  core::Pose X = Rotation(30, {1, 2, 3});
  X.translation() = Eigen::Vector3d(0.1, -0.2, 0.7);
  return X;
}

TEST(ComparePoses, TheTruthItselfHasNoError) {
  const PoseErrors e = ComparePoses(Cross(0.02), {}, Truth(), Truth());
  EXPECT_NEAR(e.rotation_deg, 0, 1e-6);
  EXPECT_NEAR(e.translation_mm, 0, 1e-9);
  EXPECT_NEAR(e.add_mm, 0, 1e-9);
  EXPECT_NEAR(e.adds_mm, 0, 1e-9);
  EXPECT_NEAR(e.mssd_mm, 0, 1e-9);
}

// A shift of (3, 4, 0) mm in the camera frame moves every point 5 mm.
TEST(ComparePoses, AShiftMovesEveryPointByItsLength) {
  core::Pose X_e = Truth();
  X_e.translation() += Eigen::Vector3d(0.003, 0.004, 0);
  const PoseErrors e = ComparePoses(Cross(0.02), {}, X_e, Truth());
  EXPECT_NEAR(e.translation_mm, 5, 1e-9);
  EXPECT_NEAR(e.add_mm, 5, 1e-9);
  EXPECT_NEAR(e.mssd_mm, 5, 1e-9);
  EXPECT_NEAR(e.rotation_deg, 0, 1e-6);
  EXPECT_LE(e.adds_mm, e.add_mm + 1e-9);
}

// A quarter turn about the object's z maps the cross onto itself: ADD counts sqrt(2) a per
// point, ADD-S nothing; without a symmetry the turn is an error of 90 degrees and MSSD sqrt(2) a,
// with the cross's 4-fold symmetry none.
TEST(ComparePoses, AQuarterTurnIsAnErrorOnlyWithoutTheSymmetry) {
  const double a = 0.02;
  const core::Pose X_e = Truth() * Rotation(90, Eigen::Vector3d::UnitZ());
  const PoseErrors plain = ComparePoses(Cross(a), {}, X_e, Truth());
  EXPECT_NEAR(plain.rotation_deg, 90, 1e-6);
  EXPECT_NEAR(plain.add_mm, 1e3 * std::sqrt(2.0) * a, 1e-6);
  EXPECT_NEAR(plain.mssd_mm, 1e3 * std::sqrt(2.0) * a, 1e-6);
  EXPECT_NEAR(plain.adds_mm, 0, 1e-9);
  EXPECT_NEAR(plain.translation_mm, 0, 1e-9);

  geometry::Symmetry fourfold;
  for (const double deg : {90.0, 180.0, 270.0})
    fourfold.discrete.push_back(Rotation(deg, Eigen::Vector3d::UnitZ()).matrix());
  const PoseErrors sym = ComparePoses(Cross(a), fourfold, X_e, Truth());
  EXPECT_NEAR(sym.rotation_deg, 0, 1e-6);
  EXPECT_NEAR(sym.mssd_mm, 0, 1e-9);
  EXPECT_NEAR(sym.add_mm, plain.add_mm, 1e-9);  // ADD ignores symmetries
  EXPECT_TRUE(sym.symmetry.isApprox(Rotation(90, Eigen::Vector3d::UnitZ()), 1e-9));
}

// A part symmetric about z turned 37 degrees about z and tilted 3 degrees: only the tilt is an
// error, and MSSD is the largest displacement the tilt alone gives a point.
TEST(ComparePoses, ContinuousSymmetryLeavesOnlyTheTilt) {
  core::Points3 ring(3, 8);
  for (int k = 0; k < 8; ++k)
    ring.col(k) = Eigen::Vector3d(0.03 * std::cos(k * std::numbers::pi / 4),
                                  0.03 * std::sin(k * std::numbers::pi / 4), 0.01 * (k % 2));
  geometry::Symmetry about_z;
  about_z.continuous_z = true;
  const core::Pose tilt = Rotation(3, Eigen::Vector3d::UnitX());
  const core::Pose X_e = Truth() * Rotation(37, Eigen::Vector3d::UnitZ()) * tilt;
  const PoseErrors e = ComparePoses(ring, about_z, X_e, Truth());
  EXPECT_NEAR(e.rotation_deg, 3, 1e-6);
  const double tilt_only = 1e3 * (tilt * ring - ring).colwise().norm().maxCoeff();
  EXPECT_NEAR(e.mssd_mm, tilt_only, 1e-6);
  const PoseErrors plain = ComparePoses(ring, {}, X_e, Truth());
  EXPECT_GT(plain.rotation_deg, 30);  // without the symmetry the turn counts
}

}  // namespace
}  // namespace stablegrasp::evaluation
