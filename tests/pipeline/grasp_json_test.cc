#include "pipeline/grasp_json.h"

#include <gtest/gtest.h>

#include "simulation/products.h"
#include "pipeline/plan_job.h"
#include "tests/grasp/reference.h"

namespace stablegrasp::pipeline {
namespace {

Eigen::Vector3d V(const nlohmann::json& j) {
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

// Everything needed is read back from the JSON text; SSM and epsilon are recomputed by the
// brute-force references, sharing no code with the planner.
class RecomputeFromJson : public ::testing::TestWithParam<std::string> {};

TEST_P(RecomputeFromJson, SsmAndEpsilonMatchTheReported) {
  PlanJobParams params;
  params.product = GetParam();
  params.nodes.spacing = 0.002;
  const PlanJobResult job = RunPlanJob(params);
  const nlohmann::json j =
      nlohmann::json::parse(GraspToJson(job.problem, job.plan, params.planner).dump());

  ASSERT_EQ(j["units"], "m");
  ASSERT_TRUE(j["force_closure"].get<bool>()) << j["reason"];
  const Eigen::Vector3d g = V(j["gravity"]).normalized(), com = V(j["center_of_mass"]);
  // Any orthonormal basis of the plane orthogonal to gravity gives the same SSM.
  const Eigen::Vector3d u = g.unitOrthogonal(), v = g.cross(u);
  std::vector<Eigen::Vector2d> pts;
  const double s = j["torque_scale"].get<double>();
  Eigen::Matrix<double, 6, Eigen::Dynamic> w(6, 0);
  for (const auto& c : j["contacts"]) {
    const Eigen::Vector3d p = V(c["position"]);
    pts.emplace_back(u.dot(p), v.dot(p));
    EXPECT_NEAR(V(c["normal"]).norm(), 1, 1e-9);
    for (const auto& f : c["cone"]) {
      const Eigen::Vector3d fd = V(f);
      // Each edge makes the friction angle with the inward normal.
      EXPECT_NEAR(fd.dot(-V(c["normal"])), 1 / std::sqrt(1 + std::pow(j["mu"].get<double>(), 2)),
                  1e-9);
      w.conservativeResize(6, w.cols() + 1);
      w.col(w.cols() - 1) << fd, s * (p - com).cross(fd);
    }
  }
  ASSERT_EQ(static_cast<int>(pts.size()), j["fingers"].get<int>());
  ASSERT_EQ(w.cols(), j["fingers"].get<int>() * j["cone_edges"].get<int>());
  const double ssm = testing::ReferenceSsm(pts, {u.dot(com), v.dot(com)});
  EXPECT_NEAR(ssm, j["ssm"].get<double>(), 1e-6 * std::abs(ssm));
  const double eps = testing::ReferenceEpsilon(w);
  EXPECT_NEAR(eps, j["epsilon"].get<double>(), 1e-6 * eps);
  EXPECT_GT(j["ssm"].get<double>(), j["initial"]["ssm"].get<double>());
  for (const char* key : {"evaluations", "generations", "time_ms", "seed", "method", "initial"})
    EXPECT_TRUE(j.contains(key)) << key;
}
INSTANTIATE_TEST_SUITE_P(Products, RecomputeFromJson,
                         ::testing::Values("box", "sphere", "irregular-1"));

}  // namespace
}  // namespace stablegrasp::pipeline
