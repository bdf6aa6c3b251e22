#include "registration/ppf.h"

#include <gtest/gtest.h>

#include <numbers>
#include <vector>

#include "registration/model_library.h"
#include "simulation/scene.h"

namespace stablegrasp::registration {
namespace {

/// The model's samples the camera at `camera_S` sees (normals facing it), moved by X_SM.
core::SurfaceNodes SeenFrom(const core::SurfaceNodes& samples_O, const core::Pose& X_SM,
                            const Eigen::Vector3d& camera_S) {
  std::vector<int> keep;
  const core::Points3 p = X_SM * samples_O.positions;
  const core::Points3 n = X_SM.linear() * samples_O.normals;
  for (int i = 0; i < samples_O.size(); ++i)
    if (n.col(i).dot(camera_S - p.col(i)) > 0) keep.push_back(i);
  return {p(Eigen::all, keep), n(Eigen::all, keep)};
}

double TurnDeg(const core::Pose& a, const core::Pose& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() * 180 / std::numbers::pi;
}

// A catalogue part seen from one side only, turned and moved by a known pose: among the
// hypotheses, one lies within the voting's quanta of the truth. A scene of another part gives
// none near it (the check can fail).
TEST(Ppf, FindsAKnownPoseOfAPartSeenFromOneSide) {
  const std::vector<geometry::PreparedModel> models = simulation::PrepareCatalogue("random");
  const ModelLibrary library(models);
  int extrusion = -1, other = -1;
  for (int i = 0; i < library.size(); ++i)
    if (library.model(i).name == "extrusion-a") extrusion = i;
    else if (other < 0) other = i;
  ASSERT_GE(extrusion, 0);
  const LibraryModel& m = library.model(extrusion);
  const PpfModel ppf(m.samples, m.diameter);
  EXPECT_GT(ppf.points(), 50);
  core::Pose X_SM = core::Pose::Identity();
  X_SM.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  X_SM.translation() = Eigen::Vector3d(0.1, -0.05, 0.6);
  const Eigen::Vector3d camera(0, 0, 1.5);
  const std::vector<PpfPose> found = ppf.Match(SeenFrom(m.samples, X_SM, camera));
  ASSERT_FALSE(found.empty());
  double best_turn = 180, best_shift = 1;
  for (const PpfPose& p : found) {
    const double shift = (p.X_SM.translation() - X_SM.translation()).norm();
    if (TurnDeg(p.X_SM, X_SM) < best_turn) best_turn = TurnDeg(p.X_SM, X_SM), best_shift = shift;
  }
  EXPECT_LT(best_turn, 12);
  EXPECT_LT(best_shift, 0.1 * m.diameter);
  // The top hypothesis is that one.
  EXPECT_LT(TurnDeg(found.front().X_SM, X_SM), 12);

  const LibraryModel& o = library.model(other);
  const std::vector<PpfPose> wrong = ppf.Match(SeenFrom(o.samples, X_SM, camera));
  for (const PpfPose& p : wrong)
    EXPECT_FALSE(TurnDeg(p.X_SM, X_SM) < 12 &&
                 (p.X_SM.translation() - X_SM.translation()).norm() < 0.1 * m.diameter)
        << o.name;
}

TEST(Ppf, ThinKeepsOnePointPerCube) {
  core::SurfaceNodes n;
  n.positions.resize(3, 4);
  n.positions << 0.001, 0.002, 0.011, 0.012, 0, 0, 0, 0, 0, 0, 0, 0;
  n.normals = Eigen::Matrix3Xd::Zero(3, 4);
  n.normals.row(2).setOnes();
  const core::SurfaceNodes t = ThinNodes(n, 0.01);
  ASSERT_EQ(t.size(), 2);
  EXPECT_DOUBLE_EQ(t.positions(0, 0), 0.001);
  EXPECT_DOUBLE_EQ(t.positions(0, 1), 0.011);
}

}  // namespace
}  // namespace stablegrasp::registration
