#include "grasp/finger_forces.h"

#include <gtest/gtest.h>

#include "tests/grasp/fixtures.h"

namespace stablegrasp::grasp {
namespace {

TEST(FingerForces, TripodOnAVerticalCylinderCarriesTheWeightByFriction) {
  // Three horizontal contacts at 120 degrees: friction (vertical cone edge, mu N) carries m g, so
  // the smallest equal normal force is m g / (3 mu).
  const double mu = 0.5, mass = 0.2, g = 9.80665;
  std::vector<Eigen::Vector3d> pos, nrm;
  for (int i = 0; i < 3; ++i) {
    const double a = 2 * std::numbers::pi * i / 3;
    nrm.emplace_back(std::cos(a), std::sin(a), 0);
    pos.push_back(0.02 * nrm.back());
  }
  const GraspProblem p = testing::Contacts(pos, nrm, mu);
  const FingerForces f =
      SolveFingerForces(p.nodes.positions, p.nodes.normals, Eigen::Vector3d::Zero(),
                        Eigen::Vector3d(0, 0, -1), mu, 8, mass, g);
  ASSERT_TRUE(f.feasible) << f.reason;
  EXPECT_NEAR(f.max_normal_force, mass * g / (3 * mu), 1e-6);
  Eigen::Vector3d total = Eigen::Vector3d::Zero(), torque = Eigen::Vector3d::Zero();
  for (int i = 0; i < 3; ++i) {
    total += f.forces[i];
    torque += pos[i].cross(f.forces[i]);
    // Inside the exact friction cone.
    const double normal = -f.forces[i].dot(nrm[i]);
    EXPECT_NEAR(normal, f.normal_forces[i], 1e-9);
    EXPECT_LE((f.forces[i] + normal * nrm[i]).norm(), mu * normal + 1e-9);
  }
  EXPECT_NEAR((total - Eigen::Vector3d(0, 0, mass * g)).norm(), 0, 1e-9);
  EXPECT_NEAR(torque.norm(), 0, 1e-9);
}

TEST(FingerForces, ContactsThatCannotLiftAreInfeasible) {
  // All pushing down on the top face: nothing holds the weight.
  const GraspProblem p =
      testing::Contacts({{0.01, 0, 0.01}, {-0.01, 0.01, 0.01}, {-0.01, -0.01, 0.01}},
                        {{0, 0, 1}, {0, 0, 1}, {0, 0, 1}}, 0.5);
  const FingerForces f =
      SolveFingerForces(p.nodes.positions, p.nodes.normals, Eigen::Vector3d::Zero(),
                        Eigen::Vector3d(0, 0, -1), 0.5, 8, 0.1);
  EXPECT_FALSE(f.feasible);
  EXPECT_FALSE(f.reason.empty());
}

}  // namespace
}  // namespace stablegrasp::grasp
