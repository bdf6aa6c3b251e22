#include "grasp/wrench_hull.h"

#include <gtest/gtest.h>

#include "core/random.h"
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

}  // namespace
}  // namespace stablegrasp::grasp
