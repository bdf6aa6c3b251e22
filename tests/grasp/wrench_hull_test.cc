#include "grasp/wrench_hull.h"

#include <gtest/gtest.h>

#include "core/random.h"
#include "grasp/force_closure.h"
#include "tests/grasp/fixtures.h"
#include "tests/grasp/reference.h"

namespace stablegrasp::grasp {
namespace {

TEST(WrenchHull, EpsilonMatchesBruteForceFacetEnumeration) {
  core::Rng rng(11);
  int checked = 0;
  for (int trial = 0; trial < 30; ++trial) {
    std::vector<Eigen::Vector3d> pos, nrm;
    for (int i = 0; i < 3; ++i) {
      const Eigen::Vector3d d =
          Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal()).normalized();
      pos.push_back(0.03 * d);
      nrm.push_back(d);
    }
    const GraspProblem p = testing::Contacts(pos, nrm, 0.6);
    const Wrenches w = PrimitiveWrenches(p.nodes.positions, p.nodes.normals, p.center_of_mass, p.mu,
                                         5, 1.0 / 0.03);
    const WrenchHull hull = AnalyzeWrenchHull(w);
    const double ref = testing::ReferenceEpsilon(w);
    EXPECT_NEAR(hull.epsilon, ref, 1e-9 + 1e-6 * ref) << "trial " << trial;
    checked += hull.force_closure ? 1 : 0;
  }
  EXPECT_GT(checked, 3);
}

TEST(WrenchHull, DegenerateInputIsReportedNotThrown) {
  Wrenches flat = Wrenches::Zero(6, 12);
  for (int j = 0; j < 12; ++j)
    flat.col(j) << std::cos(j), std::sin(j), 0, 0, 0, 0;  // all in a 2-D plane
  WrenchHull h;
  EXPECT_NO_THROW(h = AnalyzeWrenchHull(flat));
  EXPECT_FALSE(h.force_closure);
  EXPECT_FALSE(h.full_dimensional);
  EXPECT_FALSE(h.reason.empty());
  EXPECT_FALSE(AnalyzeWrenchHull(Wrenches::Zero(6, 3)).force_closure);  // too few points
}

/// `count` random grasps of 3-5 contacts on a 20 mm sphere; every other one with its normals in
/// one plane (nearly degenerate wrench sets, where qhull's unmerged hull gives up).
std::vector<Wrenches> RandomGrasps(int count, uint64_t seed) {
  core::Rng rng(seed);
  std::vector<Wrenches> out;
  for (int g = 0; g < count; ++g) {
    const int contacts = 3 + g % 3;
    core::Points3 pos(3, contacts), nrm(3, contacts);
    for (int i = 0; i < contacts; ++i) {
      const Eigen::Vector3d v = Eigen::Vector3d(rng.Uniform(-1, 1), rng.Uniform(-1, 1),
                                                g % 2 ? rng.Uniform(-1, 1) : 0.0)
                                    .normalized();
      pos.col(i) = 0.02 * v, nrm.col(i) = v;
    }
    out.push_back(PrimitiveWrenches(pos, nrm, Eigen::Vector3d::Zero(), 0.5, 8, 50.0));
  }
  return out;
}

// The fast path (unmerged facets, merged only where qhull stops on precision) decides every grasp
// as the merged hull alone does and gives its epsilon to 1e-9.
TEST(WrenchHull, FastPathAgreesWithTheMergedHull) {
  int closed = 0;
  for (const Wrenches& w : RandomGrasps(400, 3)) {
    const WrenchHull fast = AnalyzeWrenchHull(w), merged = AnalyzeWrenchHull(w, 1e-12, true);
    ASSERT_EQ(fast.force_closure, merged.force_closure);
    ASSERT_EQ(fast.full_dimensional, merged.full_dimensional);
    EXPECT_NEAR(fast.epsilon, merged.epsilon, 1e-9 * (1 + merged.epsilon));
    closed += fast.force_closure ? 1 : 0;
  }
  EXPECT_GT(closed, 60);
}

// ClosedWithMargin (12 LPs, the hull only between its bounds) says epsilon >= e exactly when the
// hull does, for margins around the grasps' own epsilons.
TEST(ForceClosure, ClosedWithMarginMatchesTheHullsEpsilon) {
  int yes = 0, no = 0;
  for (const Wrenches& w : RandomGrasps(150, 4)) {
    const WrenchHull hull = AnalyzeWrenchHull(w);
    for (const double e : {1e-4, 0.01, 0.03, 0.06, 0.1}) {
      const bool want = hull.force_closure && hull.epsilon >= e;
      EXPECT_EQ(ClosedWithMargin(w, e), want) << "epsilon " << hull.epsilon << ", margin " << e;
      (want ? yes : no) += 1;
    }
  }
  EXPECT_GT(yes, 50);
  EXPECT_GT(no, 50);
}

// The three-contact plane condition is necessary: whenever it says no, the LP finds no closure;
// and it does say no to most random triangles.
TEST(ForceClosure, ConesMeetingTheContactPlaneIsNecessaryForThreeContacts) {
  core::Rng rng(7);
  int rejected = 0, closed = 0;
  for (int g = 0; g < 3000; ++g) {
    core::Points3 pos(3, 3), nrm(3, 3);
    for (int i = 0; i < 3; ++i) {
      const Eigen::Vector3d v =
          Eigen::Vector3d(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1)).normalized();
      pos.col(i) = 0.02 * v;
      // Normals radial, or turned off it by up to 30 degrees (surfaces are not spheres).
      const Eigen::Vector3d w =
          Eigen::Vector3d(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1)) * 0.5;
      nrm.col(i) = (v + (g % 2 ? w : Eigen::Vector3d::Zero())).normalized();
    }
    const double mu[3] = {0.5, 0.3, 0.8};
    const bool lp = TestForceClosure(PrimitiveWrenches(pos, nrm, Eigen::Vector3d::Zero(),
                                                       std::vector<double>(mu, mu + 3), 8, 50.0))
                        .force_closure;
    const bool plane = ConesMeetTheContactPlane(pos, nrm, mu);
    if (!plane) {
      EXPECT_FALSE(lp) << "grasp " << g;
    }
    rejected += plane ? 0 : 1;
    closed += lp ? 1 : 0;
  }
  EXPECT_GT(rejected, 1500);
  EXPECT_GT(closed, 100);
}

}  // namespace
}  // namespace stablegrasp::grasp
