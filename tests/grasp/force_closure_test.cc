#include "grasp/force_closure.h"

#include <gtest/gtest.h>

#include "core/random.h"
#include "grasp/wrench_hull.h"
#include "tests/grasp/fixtures.h"
#include "tests/grasp/reference.h"

namespace stablegrasp::grasp {
namespace {

Wrenches WrenchesOf(const GraspProblem& p) {
  return PrimitiveWrenches(p.nodes.positions, p.nodes.normals, p.center_of_mass, p.mu, p.cone_edges,
                           ResolveTorqueScale(p));
}

struct Verdicts {
  bool lp, hull, glpk;
};
Verdicts Judge(const GraspProblem& p) {
  const Wrenches w = WrenchesOf(p);
  return {TestForceClosure(w).force_closure, AnalyzeWrenchHull(w).force_closure,
          testing::ReferenceForceClosure(w)};
}

TEST(FrictionCone, EdgesAreUnitAndAtTheFrictionAngle) {
  const Eigen::Vector3d n = Eigen::Vector3d(1, 2, 2).normalized();
  const Eigen::Matrix3Xd cone = FrictionConeEdges(n, 0.5, 8);
  for (int j = 0; j < 8; ++j) {
    EXPECT_NEAR(cone.col(j).norm(), 1, 1e-12);
    EXPECT_NEAR(std::acos(cone.col(j).dot(-n)), std::atan(0.5), 1e-12);
  }
}

TEST(ForceClosure, ThreeFingersAround120DegreesClose) {
  const double r = 0.02;
  std::vector<Eigen::Vector3d> pos, nrm;
  for (int i = 0; i < 3; ++i) {
    const double a = 2 * std::numbers::pi * i / 3;
    nrm.emplace_back(std::cos(a), std::sin(a), 0);
    pos.push_back(r * nrm.back());
  }
  const Verdicts v = Judge(testing::Contacts(pos, nrm, 0.5));
  EXPECT_TRUE(v.lp && v.hull && v.glpk);
}

TEST(ForceClosure, PinchClosesOnlyWhileTheSqueezeLineIsInsideTheCones) {
  // Thumb on the -x face of a 40 mm wide box, two fingers on the +x face offset by d along y.
  const double w = 0.04, mu = 0.5;
  for (const double offset : {0.0, 0.005}) {  // d / w = 0.125 < mu
    const Verdicts v = Judge(
        testing::Contacts({{-w / 2, 0, 0}, {w / 2, offset - 0.004, 0}, {w / 2, offset + 0.004, 0}},
                          {{-1, 0, 0}, {1, 0, 0}, {1, 0, 0}}, mu));
    EXPECT_TRUE(v.lp && v.hull && v.glpk) << offset;
  }
  // Both fingers displaced by more than mu * w: the squeeze line leaves the thumb's cone.
  const Verdicts v = Judge(testing::Contacts({{-w / 2, 0, 0}, {w / 2, 0.03, 0}, {w / 2, 0.035, 0}},
                                             {{-1, 0, 0}, {1, 0, 0}, {1, 0, 0}}, mu));
  EXPECT_FALSE(v.lp || v.hull || v.glpk);
}

TEST(ForceClosure, AllContactsOnOneFaceNeverClose) {
  const Verdicts v = Judge(testing::Contacts(
      {{0.01, 0.01, 0.01}, {-0.01, 0.01, 0.01}, {0, -0.01, 0.01}, {0.005, 0, 0.01}},
      {{0, 0, 1}, {0, 0, 1}, {0, 0, 1}, {0, 0, 1}}, 1.0));
  EXPECT_FALSE(v.lp || v.hull || v.glpk);
}

TEST(ForceClosure, CollinearContactsAreDegenerateNotACrash) {
  // Three contacts on one vertical line of a cylinder, and three antipodal-in-line contacts.
  const Verdicts a = Judge(testing::Contacts({{0.02, 0, -0.01}, {0.02, 0, 0}, {0.02, 0, 0.01}},
                                             {{1, 0, 0}, {1, 0, 0}, {1, 0, 0}}, 0.5));
  EXPECT_FALSE(a.lp || a.hull || a.glpk);
  const Verdicts b = Judge(testing::Contacts({{-0.02, 0, 0}, {0.02, 0, 0}, {0.01, 0, 0}},
                                             {{-1, 0, 0}, {1, 0, 0}, {1, 0, 0}}, 0.5));
  EXPECT_FALSE(b.lp || b.hull ||
               b.glpk);  // every line of action through one axis: no torque about it
}

TEST(ForceClosure, LinearProgramAgreesWithGlpkAndQhullOnRandomGrasps) {
  core::Rng rng(7);
  int closed = 0, open = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const int n = 3 + trial % 3;
    std::vector<Eigen::Vector3d> pos, nrm;
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d d =
          Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal()).normalized();
      pos.push_back(0.02 * d);
      nrm.push_back(d);  // sphere contacts
    }
    GraspProblem p = testing::Contacts(pos, nrm, rng.Uniform(0.1, 1.0));
    p.cone_edges = 4 + trial % 5;
    const Wrenches w = WrenchesOf(p);
    const ClosureTest lp = TestForceClosure(w);
    const WrenchHull hull = AnalyzeWrenchHull(w);
    const bool ref = testing::ReferenceForceClosure(w);
    // Near the boundary the three may differ by rounding; elsewhere they must agree.
    if (hull.force_closure && hull.epsilon < 1e-6) continue;
    EXPECT_EQ(lp.force_closure, ref) << "trial " << trial;
    EXPECT_EQ(lp.force_closure, hull.force_closure) << "trial " << trial;
    (lp.force_closure ? closed : open)++;
  }
  EXPECT_GT(closed, 50);
  EXPECT_GT(open, 50);
}

TEST(ProjectedCones, PaperEq2HoldsForACentredTripodAndFailsForAOneSidedOne) {
  std::vector<Eigen::Vector3d> pos, nrm;
  for (int i = 0; i < 3; ++i) {
    const double a = 2 * std::numbers::pi * i / 3;
    nrm.emplace_back(std::cos(a), std::sin(a), 0);
    pos.push_back(0.02 * nrm.back());
  }
  const Eigen::Vector3d g(0, 0, -1);
  EXPECT_TRUE(ProjectedComInsideCones(testing::Contacts(pos, nrm, 0.5).nodes.positions,
                                      testing::Contacts(pos, nrm, 0.5).nodes.normals,
                                      Eigen::Vector3d::Zero(), g, 0.5, 8));
  // Centre of mass far to the side: outside the inward cones of the far contacts.
  EXPECT_FALSE(ProjectedComInsideCones(testing::Contacts(pos, nrm, 0.5).nodes.positions,
                                       testing::Contacts(pos, nrm, 0.5).nodes.normals,
                                       Eigen::Vector3d(0.015, 0.0, 0), g, 0.1, 8));
}

}  // namespace
}  // namespace stablegrasp::grasp
