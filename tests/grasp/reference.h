#pragma once
// Independent reference implementations for the grasp tests: brute force, no shared code with
// grasp/ beyond the input types.

#include <glpk.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "core/types.h"

namespace stablegrasp::testing {

/// SSM by brute force: an edge (i, j) of the hull has every other point on its left.
inline double ReferenceSsm(const std::vector<Eigen::Vector2d>& p, const Eigen::Vector2d& h) {
  const int n = static_cast<int>(p.size());
  auto cross = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() * b.y() - a.y() * b.x();
  };
  auto seg = [](const Eigen::Vector2d& q, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    const double t = std::clamp((q - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
    return (a + t * (b - a) - q).norm();
  };
  bool inside = true, any_edge = false;
  double line_min = std::numeric_limits<double>::infinity(), seg_min = line_min;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      if (i == j) continue;
      bool edge = true;
      for (int k = 0; k < n && edge; ++k)
        if (k != i && k != j && cross(p[j] - p[i], p[k] - p[i]) <= 0) edge = false;
      if (!edge) continue;
      any_edge = true;
      const double d = cross(p[j] - p[i], h - p[i]) / (p[j] - p[i]).norm();
      if (d < 0) inside = false;
      line_min = std::min(line_min, d);
      seg_min = std::min(seg_min, seg(h, p[i], p[j]));
    }
  if (!any_edge) {  // collinear: distance to the farthest-apart pair's segment
    double best = std::numeric_limits<double>::infinity();
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j) best = std::min(best, seg(h, p[i], p[j]));
    return -best;
  }
  return inside ? line_min : -seg_min;
}

/// Ferrari-Canny epsilon by enumerating every 6-subset of the 6-D points as a candidate facet;
/// returns 0 when the origin is not strictly inside.
inline double ReferenceEpsilon(const Eigen::Matrix<double, 6, Eigen::Dynamic>& w) {
  const int k = static_cast<int>(w.cols());
  double best = std::numeric_limits<double>::infinity();
  bool supported = false;
  std::vector<int> c = {0, 1, 2, 3, 4, 5};
  const double tol = 1e-10;
  while (true) {
    Eigen::Matrix<double, 5, 6> d;
    for (int r = 0; r < 5; ++r) d.row(r) = (w.col(c[r + 1]) - w.col(c[0])).transpose();
    Eigen::FullPivLU<Eigen::Matrix<double, 5, 6>> lu(d);
    if (lu.rank() == 5) {
      Eigen::Matrix<double, 6, 1> n = lu.kernel().col(0).normalized();
      const double off = n.dot(w.col(c[0]));
      const Eigen::VectorXd side = (n.transpose() * w).transpose().array() - off;
      const bool below = side.maxCoeff() <= tol, above = side.minCoeff() >= -tol;
      if (below || above) {
        if (above) n = -n;  // make the outward side positive: points satisfy n.x <= off'
        const double offset = n.dot(w.col(c[0]));
        if (offset <= tol) return 0;  // origin on or outside this facet
        best = std::min(best, offset);
        supported = true;
      }
    }
    int i = 5;
    while (i >= 0 && c[i] == k - 6 + i) --i;
    if (i < 0) break;
    ++c[i];
    for (int j = i + 1; j < 6; ++j) c[j] = c[j - 1] + 1;
  }
  return supported ? best : 0;
}

/// Force closure by GLPK: max t s.t. W l = 0, sum l = 1, l >= t; closure iff t > tol and the
/// points span R^6 affinely.
inline bool ReferenceForceClosure(const Eigen::Matrix<double, 6, Eigen::Dynamic>& w) {
  const int k = static_cast<int>(w.cols());
  Eigen::MatrixXd aff(7, k);
  aff.topRows(6) = w;
  aff.row(6).setOnes();
  if (Eigen::FullPivLU<Eigen::MatrixXd>(aff).rank() < 7) return false;
  glp_prob* lp = glp_create_prob();
  glp_set_obj_dir(lp, GLP_MAX);
  glp_add_rows(lp, 7 + k);
  glp_add_cols(lp, k + 1);
  std::vector<int> ia{0}, ja{0};
  std::vector<double> ar{0};
  for (int r = 0; r < 6; ++r) {
    glp_set_row_bnds(lp, r + 1, GLP_FX, 0, 0);
    for (int j = 0; j < k; ++j) ia.push_back(r + 1), ja.push_back(j + 1), ar.push_back(w(r, j));
  }
  glp_set_row_bnds(lp, 7, GLP_FX, 1, 1);
  for (int j = 0; j < k; ++j) {
    ia.push_back(7), ja.push_back(j + 1), ar.push_back(1);
    glp_set_row_bnds(lp, 8 + j, GLP_LO, 0, 0);
    ia.push_back(8 + j), ja.push_back(j + 1), ar.push_back(1);
    ia.push_back(8 + j), ja.push_back(k + 1), ar.push_back(-1);
    glp_set_col_bnds(lp, j + 1, GLP_LO, 0, 0);
  }
  glp_set_col_bnds(lp, k + 1, GLP_FR, 0, 0);
  glp_set_obj_coef(lp, k + 1, 1);
  glp_load_matrix(lp, static_cast<int>(ia.size()) - 1, ia.data(), ja.data(), ar.data());
  glp_smcp parm;
  glp_init_smcp(&parm);
  parm.msg_lev = GLP_MSG_OFF;
  const int ret = glp_simplex(lp, &parm);
  const bool closed = ret == 0 && glp_get_status(lp) == GLP_OPT && glp_get_obj_val(lp) > 1e-9;
  glp_delete_prob(lp);
  return closed;
}

}  // namespace stablegrasp::testing
