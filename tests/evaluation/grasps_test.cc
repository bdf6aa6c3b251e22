#include "evaluation/grasps.h"

#include <gtest/gtest.h>

#include "geometry/primitives.h"

namespace stablegrasp::evaluation {
namespace {

GraspAtTruth Accepted(int truth_index, bool holds, const std::string& reason = "") {
  GraspAtTruth g;
  g.truth_index = truth_index;
  g.check.holds = holds;
  g.check.landed = true;
  g.check.accessible = true;
  g.check.reason = reason;
  return g;
}

// Every ground-truth object an accepted grasp does not hold is counted once, under the kind of
// its first accepted grasp's reason (finger numbers and parenthesised details left out), or under
// "no accepted grasp" when no accepted grasp is on it.
TEST(GraspTruthTally, CountsWhyEachObjectIsNotHeld) {
  GraspTruthTally tally;
  tally.AddImage(5,
                 {Accepted(0, true), Accepted(1, false, "finger 2 touched another product first"),
                  Accepted(2, false, "finger 0 touched another product first"),
                  Accepted(2, false, "not force closed where the fingertips land"),
                  Accepted(3, false,
                           "the true centre of mass is outside the support polygon (SSM -1.08 "
                           "mm)"),
                  Accepted(-1, true)});
  tally.AddImage(2, {Accepted(1, true), Accepted(0, false, "finger 12 starts inside a solid")});
  EXPECT_EQ(tally.ground_truth_objects, 7);
  EXPECT_EQ(tally.held, 2);
  const std::map<std::string, int> expected = {
      {"finger N touched another product first", 2},
      {"the true centre of mass is outside the support polygon", 1},
      {"no accepted grasp", 1},  // truth 4 of the first image
      {"finger N starts inside a solid", 1}};
  EXPECT_EQ(tally.not_held, expected);
  EXPECT_EQ(tally.off_truth, 1);
  int not_held = 0;
  for (const auto& [why, count] : tally.not_held) not_held += count;
  EXPECT_EQ(not_held + tally.held, tally.ground_truth_objects);
  const nlohmann::json j = tally.ToJson();
  EXPECT_EQ(j["not_held"]["no accepted grasp"], 1);
  EXPECT_EQ(j["accepted_grasps_off_truth"], 1);
  EXPECT_NE(tally.Line().find("not held, 2: finger N touched another product first"),
            std::string::npos)
      << tally.Line();
}

// A box on another is the top layer, the one under it is not; a box beside them, and one that
// only leans against the stack's side, are; the top layer's held ones are counted.
TEST(TopLayer, WhatRestsOnAnObjectTakesItOutOfTheTopLayer) {
  const core::TriangleMesh box = geometry::MakeBox({0.04, 0.04, 0.02});
  const std::map<int, TrueModel> models = {{1, {&box, Eigen::Vector3d::Zero()}}};
  auto at = [](double x, double z) {
    datasets::GroundTruth g;
    g.obj_id = 1;
    core::Pose X = core::Pose::Identity();
    X.translation() = Eigen::Vector3d(x, 0, z);
    g.X_CO = X;
    return g;
  };
  // 0 under 1; 2 apart; 3 against the stack's side (x 0.0401), its top below 1's bottom.
  const std::vector<datasets::GroundTruth> truth = {at(0, 0.01), at(0.01, 0.03), at(0.2, 0.01),
                                                    at(-0.0401, 0.005)};
  EXPECT_EQ(TopLayer(truth, models, core::Pose::Identity()), (std::vector<int>{1, 2, 3}));
  GraspTruthTally tally;
  tally.AddImage(4, {Accepted(1, true), Accepted(0, true)}, {1, 2, 3});
  EXPECT_EQ(tally.top_layer, 3);
  EXPECT_EQ(tally.top_layer_held, 1);
  EXPECT_EQ(tally.ToJson().at("top_layer_held_share"), 1.0 / 3);
}

}  // namespace
}  // namespace stablegrasp::evaluation
