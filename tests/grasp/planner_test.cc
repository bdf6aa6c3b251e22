#include "grasp/planner.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <numbers>
#include <string>

#include "core/error.h"
#include "grasp/support_polygon.h"
#include "tests/grasp/fixtures.h"

namespace stablegrasp::grasp {
namespace {

constexpr double kR = 0.02;

// The paper's oracle: on a circle the best support polygon is the regular one, SSM = r cos(pi/n).
class CylinderOptimum : public ::testing::TestWithParam<int> {};

TEST_P(CylinderOptimum, GaReaches99PercentFromSeveralSeeds) {
  const int fingers = GetParam();
  const GraspProblem p =
      testing::CylinderRings(kR, 60, 5, 0.03, fingers);  // 6 degree steps fit 3, 4, 5
  const double optimum = kR * std::cos(std::numbers::pi / fingers);
  for (uint64_t seed : {1, 2, 3, 4, 5}) {
    PlannerParams params;
    params.seed = seed;
    const PlanResult r = PlanGrasp(p, params);
    EXPECT_TRUE(r.force_closure) << r.reason;
    EXPECT_GE(r.best.ssm, 0.99 * optimum) << "seed " << seed;
    EXPECT_LE(r.best.ssm, optimum + 1e-12);
    EXPECT_GT(r.hull.epsilon, 0);
    EXPECT_EQ(static_cast<int>(r.best.nodes.size()), fingers);
  }
}
// Exact search proves the analytic optimum, on 1,800 nodes (exhaustive search is out of reach).
TEST_P(CylinderOptimum, ExactProvesTheAnalyticOptimum) {
  const int fingers = GetParam();
  const GraspProblem p = testing::CylinderRings(kR, 360, 5, 0.03, fingers);
  PlannerParams params;
  params.method = Method::kExact;
  const PlanResult r = PlanGrasp(p, params);
  EXPECT_TRUE(r.force_closure) << r.reason;
  EXPECT_TRUE(r.proven_optimal);
  EXPECT_NEAR(r.best.ssm, kR * std::cos(std::numbers::pi / fingers), 1e-12);
}
INSTANTIATE_TEST_SUITE_P(Fingers, CylinderOptimum, ::testing::Values(3, 4, 5));

TEST(Planner, ExhaustiveFindsTheOptimumAndGaMatchesIt) {
  const GraspProblem p = testing::CylinderRings(kR, 12, 2, 0.02, 3);  // 24 nodes: 2024 triples
  PlannerParams ex;
  ex.method = Method::kExhaustive;
  const PlanResult best = PlanGrasp(p, ex);
  EXPECT_EQ(best.evaluations, 2024);
  EXPECT_TRUE(best.complete);
  EXPECT_NEAR(best.best.ssm, kR / 2, 1e-12);
  const PlanResult ga = PlanGrasp(p, {});
  EXPECT_NEAR(ga.best.ssm, best.best.ssm, 1e-12);
}

TEST(Planner, GaBeatsRandomSearchAtTheSameBudget) {
  const GraspProblem p = testing::CylinderRings(kR, 360, 4, 0.03, 5);
  int wins = 0;
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    PlannerParams ga;
    ga.seed = seed;
    const PlanResult g = PlanGrasp(p, ga);
    PlannerParams rs;
    rs.method = Method::kRandom;
    rs.seed = seed;
    rs.max_evaluations = g.evaluations;
    const PlanResult r = PlanGrasp(p, rs);
    EXPECT_EQ(r.evaluations, g.evaluations);
    wins += g.best.ssm > r.best.ssm ? 1 : 0;
  }
  EXPECT_EQ(wins, 5);
}

TEST(Planner, SameSeedSameGraspAndTheInitialIsKept) {
  const GraspProblem p = testing::CylinderRings(kR, 90, 3, 0.03, 4);
  PlannerParams params;
  params.seed = 9;
  const PlanResult a = PlanGrasp(p, params), b = PlanGrasp(p, params);
  EXPECT_EQ(a.best.nodes, b.best.nodes);
  EXPECT_EQ(a.initial.nodes, b.initial.nodes);
  EXPECT_EQ(a.evaluations, b.evaluations);
  EXPECT_LT(a.initial.ssm, a.best.ssm);
  ASSERT_FALSE(a.best_ssm_history.empty());
  EXPECT_DOUBLE_EQ(a.best_ssm_history.back(), a.best.ssm);
}

TEST(Planner, HandLimitsAreRespected) {
  GraspProblem p = testing::CylinderRings(kR, 60, 3, 0.03, 3);
  p.hand.max_span = 0.03;  // less than the 34.6 mm side of the inscribed equilateral triangle
  const PlanResult r = PlanGrasp(p, {});
  for (size_t i = 0; i < r.best.nodes.size(); ++i)
    for (size_t j = i + 1; j < r.best.nodes.size(); ++j) {
      const double d =
          (p.nodes.positions.col(r.best.nodes[i]) - p.nodes.positions.col(r.best.nodes[j])).norm();
      EXPECT_LE(d, 0.03);
      EXPECT_GE(d, p.hand.min_spacing);
    }
  EXPECT_LT(r.best.ssm, kR / 2 - 1e-4);
}

TEST(Planner, ThinSheetWithTinyFrictionHasNoForceClosure) {
  // A 1 mm thick 40 mm square sheet, nodes on both faces; mu tiny: nothing resists sliding
  // in-plane.
  GraspProblem p;
  std::vector<Eigen::Vector3d> pos, nrm;
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < 8; ++j)
      for (int s : {-1, 1}) {
        pos.emplace_back(-0.02 + 0.04 * i / 7, -0.02 + 0.04 * j / 7, 0.0005 * s);
        nrm.emplace_back(0, 0, s);
      }
  p = testing::Contacts(pos, nrm, 1e-4);
  p.fingers = 3;
  PlannerParams params;
  params.max_generations = 150;
  const PlanResult r = PlanGrasp(p, params);
  EXPECT_FALSE(r.force_closure);
  EXPECT_FALSE(r.reason.empty());
  EXPECT_EQ(static_cast<int>(r.best.nodes.size()), 3);  // the best configuration is still returned
}

TEST(Planner, PaperEq2CriterionPlansAndIsVerifiedBy6DHull) {
  PlannerParams params;
  params.criterion = ClosureCriterion::kProjectedCones;
  // One ring: the regular triangle satisfies Eq. 2 and is 6-D force closed.
  const PlanResult flat = PlanGrasp(testing::CylinderRings(kR, 60, 1, 0, 3), params);
  EXPECT_GE(flat.best.ssm, 0.99 * kR / 2);
  EXPECT_TRUE(flat.best.closure);
  EXPECT_TRUE(flat.force_closure) << flat.reason;
  // Several rings: Eq. 2 only sees the top view and happily picks a steeply tilted triangle, whose
  // internal (squeeze) forces must lie in its plane, outside the friction cones. The 6-D check
  // catches it and says so; the default wrench criterion plans a closed one on the same nodes.
  // (From random starts only: the seeded polygons would hand it a level triangle.)
  const GraspProblem rings = testing::CylinderRings(kR, 60, 5, 0.03, 3);
  params.seed_polygons = 0;
  const PlanResult tilted = PlanGrasp(rings, params);
  EXPECT_TRUE(tilted.best.closure);
  EXPECT_FALSE(tilted.force_closure);
  EXPECT_NE(tilted.reason.find("wrench-hull"), std::string::npos) << tilted.reason;
  EXPECT_TRUE(PlanGrasp(rings, {}).force_closure);
}

TEST(Planner, RejectsBadProblems) {
  GraspProblem p = testing::CylinderRings(kR, 12, 1, 0, 3);
  p.fingers = 6;
  EXPECT_THROW(PlanGrasp(p), core::InputError);
  p.fingers = 2;
  EXPECT_THROW(PlanGrasp(p), core::InputError);
  p.fingers = 3;
  p.mu = 0;
  EXPECT_THROW(PlanGrasp(p), core::InputError);
  p.mu = 0.5;
  p.nodes.positions(0, 0) = std::nan("");
  EXPECT_THROW(PlanGrasp(p), core::InputError);
  GraspProblem few = testing::CylinderRings(kR, 2, 1, 0, 3);
  EXPECT_THROW(PlanGrasp(few), core::InputError);
  PlannerParams rs;
  rs.method = Method::kRandom;  // random search needs a budget
  EXPECT_THROW(PlanGrasp(testing::CylinderRings(kR, 12, 1, 0, 3), rs), core::InputError);
  PlannerParams ex;
  ex.method = Method::kExhaustive;
  ex.exhaustive_limit = 1000;
  EXPECT_THROW(PlanGrasp(testing::CylinderRings(kR, 60, 5, 0.03, 5), ex), core::InputError);
}

// One criterion (issue #13): on a part whose SSM optimum is closed only marginally (its epsilon
// below the final check's min_epsilon), every method returns a grasp that passes the final
// check, and exhaustive and exact return the best such grasp (an oracle from the wrench hulls
// of all triples, best SSM first); the GA gets 99 % of it. Before, the GA and exhaustive search
// returned the marginal optimum and reported "closed only marginally".
TEST(Planner, NeverReturnsAMarginalGraspWhenABetterMarginedOneExists) {
  // Ring A (radius 20 mm, the SSM optimum): normals tilted 25 degrees up, near the edge of the
  // 26.6-degree friction cone (mu 0.5), so it holds its weight only just. Ring B (17 mm, turned
  // 60 degrees): level normals, a wide margin. Both rings' nodes mixed: 12 nodes.
  std::vector<Eigen::Vector3d> pos, nrm;
  for (int k = 0; k < 6; ++k) {
    const double a = 2 * std::numbers::pi * k / 6;
    const Eigen::Vector3d radial(std::cos(a), std::sin(a), 0);
    const bool ring_a = k % 2 == 0;
    const double tilt = ring_a ? 25 * std::numbers::pi / 180 : 0;
    for (const double z : {-0.004, 0.004}) {
      pos.push_back((ring_a ? 0.02 : 0.017) * radial + Eigen::Vector3d(0, 0, z));
      nrm.push_back(std::cos(tilt) * radial + std::sin(tilt) * Eigen::Vector3d::UnitZ());
    }
  }
  GraspProblem p = testing::Contacts(pos, nrm, 0.5);
  p.fingers = 3;
  PlannerParams ex;
  ex.method = Method::kExhaustive;
  ex.min_epsilon = 0;
  const PlanResult unconstrained = PlanGrasp(p, ex);
  ASSERT_TRUE(unconstrained.hull.force_closure);
  const double margin = 2 * unconstrained.hull.epsilon;  // the SSM optimum is now marginal
  // The oracle: triples by SSM, the first within the hand limits whose hull keeps the margin.
  struct Triple {
    double ssm;
    std::vector<int> nodes;
  };
  std::vector<Triple> triples;
  const int n = p.nodes.size();
  auto apart = [&](int a, int b) {
    const double d = (p.nodes.positions.col(a) - p.nodes.positions.col(b)).norm();
    return d >= p.hand.min_spacing && d <= p.hand.max_span;
  };
  for (int a = 0; a < n; ++a)
    for (int b = a + 1; b < n; ++b)
      for (int c = b + 1; c < n; ++c)
        if (apart(a, b) && apart(b, c) && apart(a, c))
          triples.push_back({EvaluateContacts(p, {a, b, c}).ssm, {a, b, c}});
  std::sort(triples.begin(), triples.end(),
            [](const Triple& x, const Triple& y) { return x.ssm > y.ssm; });
  double oracle = -1;
  for (const Triple& t : triples)
    if (EvaluateContacts(p, t.nodes, margin).force_closure) {
      oracle = t.ssm;
      break;
    }
  ASSERT_GT(oracle, 0);
  ASSERT_LT(oracle, unconstrained.best.ssm - 1e-9) << "the margin should bind";
  for (const Method method : {Method::kExhaustive, Method::kExact, Method::kGenetic}) {
    PlannerParams params;
    params.method = method;
    params.min_epsilon = margin;
    const PlanResult r = PlanGrasp(p, params);
    EXPECT_TRUE(r.force_closure) << ToString(method) << ": " << r.reason;
    EXPECT_GE(r.hull.epsilon, margin) << ToString(method);
    if (method == Method::kGenetic) {
      EXPECT_GE(r.best.ssm, 0.99 * oracle);
    } else {
      EXPECT_NEAR(r.best.ssm, oracle, 1e-12) << ToString(method);
      EXPECT_TRUE(r.proven_optimal) << ToString(method);
    }
  }
}

// Exact search above its size limit is refused with the limit; within it, it says it is proven.
TEST(Planner, ExactSearchRefusesTooManyNodesAndProvesOtherwise) {
  const GraspProblem p = testing::CylinderRings(kR, 60, 5, 0.03, 4);  // 300 nodes
  PlannerParams params;
  params.method = Method::kExact;
  params.exact_limit = 200;
  try {
    PlanGrasp(p, params);
    ADD_FAILURE() << "no refusal";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("limit 200"), std::string::npos) << e.what();
  }
  params.exact_limit = 300;
  const PlanResult r = PlanGrasp(p, params);
  EXPECT_TRUE(r.proven_optimal);
  EXPECT_NEAR(r.best.ssm, kR * std::cos(std::numbers::pi / 4), 1e-12);
}

// auto (plan's default): proven where the proof is short; where it gives up (here after 20
// partial cycles), the full GA from the same seed runs too, so the result is never below the
// GA's; above exact's node limit it is the GA's, not a refusal.
TEST(Planner, AutoIsProvenOrAtLeastTheGa) {
  const GraspProblem p = testing::CylinderRings(kR, 60, 5, 0.03, 4);  // 300 nodes, 4 fingers
  PlannerParams ga;
  ga.seed = 3;
  const PlanResult by_ga = PlanGrasp(p, ga);
  PlannerParams automatic = ga;
  automatic.method = Method::kAuto;
  const PlanResult proven = PlanGrasp(p, automatic);
  EXPECT_TRUE(proven.proven_optimal);
  EXPECT_FALSE(proven.fallback_ga);
  EXPECT_NEAR(proven.best.ssm, kR * std::cos(std::numbers::pi / 4), 1e-12);
  automatic.auto_max_steps = 20;
  const PlanResult gave_up = PlanGrasp(p, automatic);
  EXPECT_FALSE(gave_up.proven_optimal);
  EXPECT_TRUE(gave_up.fallback_ga);
  EXPECT_GE(gave_up.bound_steps, 20);
  EXPECT_GE(gave_up.best.ssm, by_ga.best.ssm);
  EXPECT_TRUE(gave_up.force_closure) << gave_up.reason;
  automatic.exact_limit = 200;
  const PlanResult over = PlanGrasp(p, automatic);
  EXPECT_EQ(over.best.ssm, by_ga.best.ssm);
  EXPECT_EQ(over.best.nodes, by_ga.best.nodes);
  EXPECT_FALSE(over.proven_optimal);
}

// An evaluation budget the short GA and the proof spend between them leaves the fallback GA
// nothing to evaluate: the answer is the best found so far, not a crash on an empty population.
TEST(Planner, AutoWhoseBudgetIsSpentBeforeTheFallbackKeepsItsBest) {
  const GraspProblem p = testing::CylinderRings(kR, 60, 5, 0.03, 4);  // 300 nodes, 4 fingers
  PlannerParams automatic;
  automatic.method = Method::kAuto;
  automatic.seed = 3;
  automatic.auto_max_steps = 20;
  automatic.max_evaluations = 300;
  const PlanResult r = PlanGrasp(p, automatic);
  EXPECT_FALSE(r.proven_optimal);
  EXPECT_TRUE(r.fallback_ga);
  EXPECT_EQ(static_cast<int>(r.best.nodes.size()), 4);
  EXPECT_GT(r.best.ssm, 0);
}

}  // namespace
}  // namespace stablegrasp::grasp
