#include "grasp/finger_forces.h"

#include <glpk.h>

#include <cmath>
#include <memory>

#include "grasp/friction_cone.h"

namespace stablegrasp::grasp {
namespace {

/// GLPK keeps an environment per thread, made on first use and freed only by glp_free_env: a
/// batch's worker threads leaked it when they ended (LeakSanitizer, `sanitize.sh full`). One
/// guard per thread that solved frees it as the thread ends.
struct GlpkThreadEnvironment {
  GlpkThreadEnvironment() = default;
  GlpkThreadEnvironment(const GlpkThreadEnvironment&) = delete;
  GlpkThreadEnvironment& operator=(const GlpkThreadEnvironment&) = delete;
  ~GlpkThreadEnvironment() { glp_free_env(); }
};

}  // namespace

FingerForces SolveFingerForces(const core::Points3& positions, const core::Points3& normals,
                               const Eigen::Vector3d& com, const Eigen::Vector3d& gravity,
                               double mu, int edges, double mass, double g) {
  FingerForces out;
  const int n = static_cast<int>(positions.cols());
  const int k = n * edges;
  // Torques scaled by 1 / (largest lever arm) for conditioning; a zero torque stays zero.
  const double arm = (positions.colwise() - com).colwise().norm().maxCoeff();
  Wrenches w = PrimitiveWrenches(positions, normals, com, mu, edges, arm > 0 ? 1.0 / arm : 1.0);
  w = w.unaryExpr(
      [](double v) { return std::abs(v) < 1e-12 ? 0.0 : v; });  // rounding noise upsets scaling
  const Eigen::Vector3d weight = mass * g * gravity.normalized();
  const double normal_per_unit = 1.0 / std::sqrt(1.0 + mu * mu);  // inward component of an edge

  thread_local GlpkThreadEnvironment environment;  // constructed before GLPK's own, freed after
  std::unique_ptr<glp_prob, decltype(&glp_delete_prob)> lp(glp_create_prob(), &glp_delete_prob);
  glp_set_obj_dir(lp.get(), GLP_MIN);
  // Columns: lambda_1..k >= 0, s >= 0 (the largest normal force). Rows: 6 balance, n bounds.
  glp_add_cols(lp.get(), k + 1);
  for (int j = 1; j <= k + 1; ++j) glp_set_col_bnds(lp.get(), j, GLP_LO, 0.0, 0.0);
  for (int j = 1; j <= k; ++j) glp_set_obj_coef(lp.get(), j, 1e-3 * normal_per_unit);
  glp_set_obj_coef(lp.get(), k + 1, 1.0);
  glp_add_rows(lp.get(), 6 + n);
  std::vector<int> ia{0}, ja{0};
  std::vector<double> ar{0};
  for (int r = 0; r < 6; ++r) {
    const double target = r < 3 ? -weight[r] : 0.0;  // sum f = -weight, sum torque = 0
    glp_set_row_bnds(lp.get(), r + 1, GLP_FX, target, target);
    for (int j = 0; j < k; ++j) {
      if (w(r, j) == 0.0) continue;
      ia.push_back(r + 1), ja.push_back(j + 1), ar.push_back(w(r, j));
    }
  }
  for (int i = 0; i < n; ++i) {  // normal_i - s <= 0
    glp_set_row_bnds(lp.get(), 7 + i, GLP_UP, 0.0, 0.0);
    for (int e = 0; e < edges; ++e)
      ia.push_back(7 + i), ja.push_back(i * edges + e + 1), ar.push_back(normal_per_unit);
    ia.push_back(7 + i), ja.push_back(k + 1), ar.push_back(-1.0);
  }
  glp_load_matrix(lp.get(), static_cast<int>(ia.size()) - 1, ia.data(), ja.data(), ar.data());
  glp_smcp params;
  glp_init_smcp(&params);
  params.msg_lev = GLP_MSG_OFF;
  params.presolve = GLP_ON;
  const int ret = glp_simplex(lp.get(), &params);
  if (ret != 0 || glp_get_status(lp.get()) != GLP_OPT) {
    out.reason = "no forces inside the friction cones hold the weight with these contacts";
    return out;
  }
  out.feasible = true;
  out.max_normal_force = glp_get_col_prim(lp.get(), k + 1);
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d f = Eigen::Vector3d::Zero();
    double normal = 0;
    for (int e = 0; e < edges; ++e) {
      const double lambda = glp_get_col_prim(lp.get(), i * edges + e + 1);
      f += lambda * w.block<3, 1>(0, i * edges + e);
      normal += lambda * normal_per_unit;
    }
    out.forces.push_back(f);
    out.normal_forces.push_back(normal);
  }
  return out;
}

}  // namespace stablegrasp::grasp
