#include "registration/icp.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include "geometry/resting_poses.h"
#include "registration/model_library.h"
#include "simulation/scene.h"

namespace stablegrasp::registration {
namespace {

/// A library of one irregular extrusion (no symmetry a small motion could slide along).
class IcpTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    std::vector<geometry::PreparedModel> models = simulation::PrepareCatalogue("random");
    std::vector<geometry::PreparedModel> one;
    for (auto& m : models)
      if (m.model.name == "extrusion-a") one.push_back(std::move(m));
    ASSERT_EQ(one.size(), 1u);
    library_ = new ModelLibrary(one);
  }
  static void TearDownTestSuite() {
    delete library_;
    library_ = nullptr;
  }
  const LibraryModel& model() const { return library_->model(0); }
  /// The model lying in its first resting pose on the belt.
  core::Pose Truth() const {
    return geometry::PlaceOnPlane(model().resting_poses[0], 0.02, -0.01, 0.7);
  }
  /// The model's samples at X_CO: a cluster the true pose explains exactly.
  core::Points3 Cluster(const core::Pose& X_CO) const { return X_CO * model().samples.positions; }

  static ModelLibrary* library_;
};
ModelLibrary* IcpTest::library_ = nullptr;

/// The turn by `deg` about `axis` through `c`, then the shift `t` (cell frame).
core::Pose Motion(const Eigen::Vector3d& c, const Eigen::Vector3d& axis, double deg,
                  const Eigen::Vector3d& t) {
  core::Pose d = core::Pose::Identity();
  d.linear() =
      Eigen::AngleAxisd(deg * std::numbers::pi / 180, axis.normalized()).toRotationMatrix();
  d.translation() = c - d.linear() * c + t;
  return d;
}

double TurnDeg(const core::Pose& a, const core::Pose& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() * 180 / std::numbers::pi;
}

// Moved off the truth by 3 degrees of yaw and 2 mm in x and y, planar ICP brings the model back
// to within a tenth of a millimetre and a tenth of a degree, and says it converged.
TEST_F(IcpTest, PlanarRecoversAKnownSmallMotion) {
  const core::Pose X = Truth();
  const core::Points3 points = Cluster(X);
  const core::Pose start =
      Motion(X.translation(), Eigen::Vector3d::UnitZ(), 3, Eigen::Vector3d(0.002, -0.002, 0)) * X;
  ASSERT_GT((start.translation() - X.translation()).norm(), 0.002);
  const IcpResult r = Icp(points, model(), start, {.max_distance = 0.008, .iterations = 50});
  EXPECT_TRUE(r.converged);
  EXPECT_GT(r.steps, 0);
  EXPECT_LT((r.X_CO.translation() - X.translation()).norm(), 1e-4);
  EXPECT_LT(TurnDeg(r.X_CO, X), 0.1);
}

// A motion in all six degrees of freedom (tilted 2 degrees, lifted 1 mm): the free ICP recovers
// it as well.
TEST_F(IcpTest, FreeRecoversATiltedMotion) {
  const core::Pose X = Truth();
  const core::Points3 points = Cluster(X);
  const core::Pose start = Motion(X.translation(), Eigen::Vector3d(1, 0.5, 0.2), 2,
                                  Eigen::Vector3d(0.0015, 0.001, 0.001)) *
                           X;
  const IcpResult r =
      Icp(points, model(), start, {.max_distance = 0.008, .iterations = 50, .planar = false});
  EXPECT_TRUE(r.converged);
  EXPECT_LT((r.X_CO.translation() - X.translation()).norm(), 1e-4);
  EXPECT_LT(TurnDeg(r.X_CO, X), 0.1);
}

// Planar ICP keeps the resting pose: a start tilted 3 degrees off the truth stays tilted (only x,
// y and the yaw move), so it cannot reach the truth.
TEST_F(IcpTest, PlanarCannotRemoveATilt) {
  const core::Pose X = Truth();
  const core::Pose start =
      Motion(X.translation(), Eigen::Vector3d::UnitX(), 3, Eigen::Vector3d::Zero()) * X;
  const IcpResult r = Icp(Cluster(X), model(), start, {.max_distance = 0.008, .iterations = 50});
  const Eigen::Vector3d up = (r.X_CO.linear() * start.linear().transpose()).col(2);
  EXPECT_NEAR(up.z(), 1.0, 1e-9);      // the tilt from the start is nil ...
  EXPECT_GT(TurnDeg(r.X_CO, X), 2.9);  // ... so the truth is still 3 degrees away
}

// A start farther off than the correspondence distance (moved by more than the part's size, so
// the moved model overlaps none of the points) finds no correspondences: the start comes back
// unchanged, not converged.
TEST_F(IcpTest, FailsFromTooFarOff) {
  const core::Pose X = Truth();
  const core::Pose start = Motion(X.translation(), Eigen::Vector3d::UnitZ(), 0,
                                  Eigen::Vector3d(model().diameter + 0.01, 0, 0)) *
                           X;
  const IcpResult r = Icp(Cluster(X), model(), start, {.max_distance = 0.008, .iterations = 50});
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.steps, 0);
  EXPECT_EQ(r.correspondences, 0);
  EXPECT_TRUE(r.X_CO.isApprox(start));
  EXPECT_GT((r.X_CO.translation() - X.translation()).norm(), model().diameter);
}

}  // namespace
}  // namespace stablegrasp::registration
