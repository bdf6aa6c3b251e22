#include "evaluation/grasps.h"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace stablegrasp::evaluation
