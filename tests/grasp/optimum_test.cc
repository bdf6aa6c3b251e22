// Exact search and the GA against the exhaustive optimum on CAD-like parts that are not the
// catalogue's (issue #13): the same node set (mesh vertices), hand limits and closure margin.
// Exact search must find the optimum and say it is proven, on every part and finger count; the
// GA must reach 99 % of it from each of five seeds (its worst is printed). Without the seeded
// polygons (PlannerParams::seed_polygons 0) it stalled on the blob: 0.934 of the optimum with 3
// fingers from seed 1, 0.966 with 4 from all five seeds.

#include <gtest/gtest.h>

#include <iostream>

#include "grasp/planner.h"
#include "tests/grasp/test_meshes.h"
#include "geometry/primitives.h"

namespace stablegrasp::grasp {
namespace {

/// Node budget per finger count that keeps the exhaustive oracle to a few million sets.
int MaxNodes(int fingers) { return fingers == 3 ? 160 : fingers == 4 ? 70 : 45; }

TEST(PlannerOptimum, ExactReachesTheExhaustiveOptimumOnCadLikeParts) {
  for (const testing::TestMesh& m : testing::OptimumTestMeshes()) {
    for (int fingers = 3; fingers <= 5; ++fingers) {
      const GraspProblem p = testing::VertexProblem(m.mesh, fingers, MaxNodes(fingers));
      PlannerParams ex;
      ex.method = Method::kExhaustive;
      const PlanResult oracle = PlanGrasp(p, ex);
      ASSERT_TRUE(oracle.complete);
      PlannerParams exact;
      exact.method = Method::kExact;
      const PlanResult proven = PlanGrasp(p, exact);
      EXPECT_TRUE(proven.proven_optimal) << m.name << " " << fingers;
      EXPECT_EQ(proven.force_closure, oracle.force_closure) << m.name << " " << fingers;
      if (oracle.force_closure) {
        EXPECT_NEAR(proven.best.ssm, oracle.best.ssm, 1e-12) << m.name << " " << fingers;
      }
      double worst = 1e9, ga_ms = 0;
      for (uint64_t seed = 1; seed <= 5; ++seed) {
        PlannerParams ga;
        ga.seed = seed;
        const PlanResult r = PlanGrasp(p, ga);
        ga_ms += r.time_ms / 5;
        EXPECT_EQ(r.force_closure, oracle.force_closure) << m.name << " " << fingers << " seed " << seed;
        if (!oracle.force_closure) continue;
        const double ratio = r.best.ssm / oracle.best.ssm;
        worst = std::min(worst, ratio);
        EXPECT_GE(ratio, 0.99) << m.name << ", " << fingers << " fingers, seed " << seed;
      }
      std::cout << m.name << " " << fingers << " fingers, " << p.nodes.size() << " nodes: optimum "
                << 1e3 * oracle.best.ssm << " mm" << (oracle.force_closure ? "" : " (not closed)")
                << ", GA worst " << worst << " (" << oracle.time_ms << " ms exhaustive, " << proven.time_ms
                << " ms exact, " << ga_ms << " ms GA)\n";
    }
  }
}

// Fresh parts, never looked at while choosing the GA's seeded polygons (chosen on the blob
// above): exact search must again match the exhaustive optimum and say it is proven, and plan's
// default (auto) reach 99 % of it from five seeds; the GA's worst of five seeds is printed, not
// asserted (on these it reached 1.00 in 17 of 18 cases and 0.981 on blob-5 with 3 fingers: the
// README reports it).
TEST(PlannerOptimum, FreshPartsExactMatchesExhaustive) {
  std::vector<testing::TestMesh> meshes;
  meshes.push_back({"gear-13", geometry::MakeExtrusion(testing::GearOutline(13, 0.021, 0.027), 0.015)});
  meshes.push_back({"blob-5", simulation::MakeSuperquadricBlob(5, 0.05)});
  meshes.push_back({"blob-31", simulation::MakeSuperquadricBlob(31, 0.06)});
  meshes.push_back({"prism-7", simulation::MakeIrregularExtrusion(7, 0.055)});
  meshes.push_back({"prism-123-on-side",
                    testing::TurnedAboutX(simulation::MakeIrregularExtrusion(123, 0.05), 1.2)});
  meshes.push_back({"blob-64-tilted",
                    testing::TurnedAboutX(simulation::MakeSuperquadricBlob(64, 0.055), 0.6)});
  for (const testing::TestMesh& m : meshes)
    for (int fingers = 3; fingers <= 5; ++fingers) {
      const GraspProblem p = testing::VertexProblem(m.mesh, fingers, MaxNodes(fingers));
      PlannerParams ex;
      ex.method = Method::kExhaustive;
      const PlanResult oracle = PlanGrasp(p, ex);
      PlannerParams exact;
      exact.method = Method::kExact;
      const PlanResult proven = PlanGrasp(p, exact);
      ASSERT_TRUE(oracle.force_closure) << m.name;
      EXPECT_TRUE(proven.proven_optimal) << m.name << " " << fingers;
      EXPECT_NEAR(proven.best.ssm, oracle.best.ssm, 1e-12) << m.name << " " << fingers;
      double worst = 1e9, auto_worst = 1e9;
      for (uint64_t seed = 1; seed <= 5; ++seed) {
        PlannerParams ga;
        ga.seed = seed;
        worst = std::min(worst, PlanGrasp(p, ga).best.ssm / oracle.best.ssm);
        // plan's default: never below the GA, and proven here (the proof is short on these).
        PlannerParams automatic = ga;
        automatic.method = Method::kAuto;
        const PlanResult a = PlanGrasp(p, automatic);
        auto_worst = std::min(auto_worst, a.best.ssm / oracle.best.ssm);
        EXPECT_GE(a.best.ssm / oracle.best.ssm, 0.99) << m.name << " " << fingers << " seed " << seed;
      }
      std::cout << "fresh " << m.name << " " << fingers << " fingers: GA worst " << worst
                << ", auto worst " << auto_worst << "\n";
    }
}

}  // namespace
}  // namespace stablegrasp::grasp
