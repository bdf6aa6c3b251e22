#include "grasp/force_closure.h"

#include <cmath>
#include <vector>

#include "grasp/support_polygon.h"
#include "grasp/wrench_hull.h"

namespace stablegrasp::grasp {
namespace {

/// Dense tableau for min c'x s.t. A x = b (b >= 0), x >= 0, with one artificial per row.
class Tableau {
 public:
  Tableau(int rows, int structural) : m_(rows), n_(structural), w_(structural + rows + 1) {
    t_.assign(static_cast<size_t>((m_ + 1) * w_), 0.0);
    basis_.resize(static_cast<size_t>(m_));
    for (int i = 0; i < m_; ++i) {
      at(i, n_ + i) = 1.0;
      basis_[static_cast<size_t>(i)] = n_ + i;
    }
  }
  double& at(int r, int c) { return t_[static_cast<size_t>(r * w_ + c)]; }
  double& rhs(int r) { return at(r, w_ - 1); }
  double& cost(int c) { return at(m_, c); }  // reduced-cost row
  int basis(int r) const { return basis_[static_cast<size_t>(r)]; }

  void Pivot(int r, int c) {
    const double p = at(r, c);
    for (int j = 0; j < w_; ++j) at(r, j) /= p;
    for (int i = 0; i <= m_; ++i) {
      if (i == r) continue;
      const double f = at(i, c);
      if (f == 0.0) continue;
      for (int j = 0; j < w_; ++j) at(i, j) -= f * at(r, j);
    }
    basis_[static_cast<size_t>(r)] = c;
  }

  /// Simplex iterations over columns [0, columns) on the current cost row. Dantzig's rule, falling
  /// back to Bland's after a run of degenerate pivots. Returns false on an iteration cap.
  bool Optimise(int columns, double tol) {
    int degenerate = 0;
    const int cap = 50 * (m_ + columns);
    for (int iter = 0; iter < cap; ++iter) {
      const bool bland = degenerate > 2 * m_;
      int enter = -1;
      double best = -tol;
      for (int j = 0; j < columns; ++j) {
        if (cost(j) < best) {
          enter = j;
          if (bland) break;
          best = cost(j);
        }
      }
      if (enter < 0) return true;
      int leave = -1;
      double ratio = 0;
      for (int i = 0; i < m_; ++i) {
        const double a = at(i, enter);
        if (a <= 1e-11) continue;
        const double q = rhs(i) / a;
        if (leave < 0 || q < ratio - 1e-14 ||
            (std::abs(q - ratio) <= 1e-14 && basis(i) < basis(leave))) {
          leave = i;
          ratio = q;
        }
      }
      if (leave < 0) return false;  // unbounded: cannot happen for our bounded problems
      degenerate = ratio <= 1e-14 ? degenerate + 1 : 0;
      Pivot(leave, enter);
    }
    return false;
  }

  int m_, n_, w_;

 private:
  std::vector<double> t_;
  std::vector<int> basis_;
};

}  // namespace

ClosureTest TestForceClosure(const Wrenches& w, double tol) {
  const int k = static_cast<int>(w.cols());
  ClosureTest result;
  if (k < 7) return result;  // a 6-D hull needs at least 7 points
  // Variables: mu_1..mu_k (l = mu + t), t. Rows: W mu + t W 1 = 0 (6), 1'mu + k t = 1.
  const int n = k + 1, m = 7;
  Tableau tab(m, n);
  const Eigen::Matrix<double, 6, 1> row_sums = w.rowwise().sum();
  for (int r = 0; r < 6; ++r) {
    for (int j = 0; j < k; ++j) tab.at(r, j) = w(r, j);
    tab.at(r, k) = row_sums[r];
    tab.rhs(r) = 0;
  }
  for (int j = 0; j < k; ++j) tab.at(6, j) = 1.0;
  tab.at(6, k) = k;
  tab.rhs(6) = 1.0;
  // Phase I: minimise the sum of artificials. Reduced costs of structurals: -column sums.
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < n; ++j) tab.cost(j) -= tab.at(i, j);
    tab.cost(tab.w_ - 1) -= tab.rhs(i);
  }
  if (!tab.Optimise(n, tol)) return result;
  if (-tab.cost(tab.w_ - 1) > tol) return result;  // infeasible: origin outside the hull
  // Drive remaining artificials out of the basis; a row where none can leave is redundant, i.e. the
  // hull is not full-dimensional.
  for (int i = 0; i < m; ++i) {
    if (tab.basis(i) < n) continue;
    int col = -1;
    double best = 1e-9;
    for (int j = 0; j < n; ++j)
      if (std::abs(tab.at(i, j)) > best) best = std::abs(tab.at(i, j)), col = j;
    if (col < 0) return result;
    tab.Pivot(i, col);
  }
  // Phase II: minimise -t. Reduced costs d_j = c_j - c_B' B^-1 A_j.
  for (int j = 0; j < tab.w_; ++j) tab.cost(j) = (j == k) ? -1.0 : 0.0;
  for (int i = 0; i < m; ++i) {
    if (tab.basis(i) != k) continue;
    for (int j = 0; j < tab.w_; ++j) tab.cost(j) += tab.at(i, j);  // c_B = -1 for t
  }
  if (!tab.Optimise(n, tol)) return result;
  double t = 0;
  for (int i = 0; i < m; ++i)
    if (tab.basis(i) == k) t = tab.rhs(i);
  result.margin = k * t;
  result.force_closure = result.margin > tol;
  return result;
}

bool ConesMeetTheContactPlane(const core::Points3& pos, const core::Points3& nrm,
                              const double* mu) {
  const Eigen::Vector3d u = (pos.col(1) - pos.col(0)).cross(pos.col(2) - pos.col(0));
  const double len = u.norm();
  if (len < 1e-15) return true;
  for (int i = 0; i < 3; ++i)
    if (std::abs(nrm.col(i).dot(u)) / len > std::sin(std::atan(mu[i])) + 1e-12) return false;
  return true;
}

bool ClosedWithMargin(const Wrenches& w, double min_epsilon) {
  if (!TestForceClosure(w).force_closure) return false;
  if (min_epsilon <= 0) return true;
  // Is the point p strictly inside the hull? Is the origin inside the hull of w - p?
  Wrenches shifted(w.rows(), w.cols());
  auto inside = [&](int axis, double at) {
    shifted = w;
    shifted.row(axis).array() -= at;
    return TestForceClosure(shifted).force_closure;
  };
  const double outer = std::sqrt(6.0) * min_epsilon;
  bool all_outer = true;
  for (int axis = 0; axis < 6 && all_outer; ++axis)
    all_outer = inside(axis, outer) && inside(axis, -outer);
  if (all_outer) return true;
  for (int axis = 0; axis < 6; ++axis)
    if (!inside(axis, min_epsilon) || !inside(axis, -min_epsilon)) return false;
  const WrenchHull hull = AnalyzeWrenchHull(w);
  return hull.force_closure && hull.epsilon >= min_epsilon;
}

bool ProjectedComInsideCones(const core::Points3& positions, const core::Points3& normals,
                             const Eigen::Vector3d& com, const Eigen::Vector3d& gravity, double mu,
                             int edges) {
  const PlaneProjection plane = PlaneProjection::OrthogonalTo(gravity);
  const Eigen::Vector2d h = plane.Project(com);
  for (Eigen::Index i = 0; i < positions.cols(); ++i) {
    const Eigen::Vector2d v = h - plane.Project(positions.col(i));
    if (v.norm() < 1e-12) continue;  // the centre of mass projects onto the apex
    const Eigen::Matrix3Xd cone = FrictionConeEdges(normals.col(i), mu, edges);
    std::vector<Eigen::Vector2d> d;
    for (int j = 0; j < edges; ++j) {
      const Eigen::Vector2d e = plane.Project(cone.col(j));
      if (e.norm() > 1e-12) d.push_back(e);
    }
    // v is in the cone spanned by the 2-D directions d iff it lies between two of them (or on one).
    const double scale = v.norm();
    bool inside = false;
    for (size_t a = 0; a < d.size() && !inside; ++a) {
      const double along = d[a].dot(v), across = d[a].x() * v.y() - d[a].y() * v.x();
      if (along > 0 && std::abs(across) <= 1e-12 * scale * d[a].norm()) inside = true;
      for (size_t b = a + 1; b < d.size() && !inside; ++b) {
        const double det = d[a].x() * d[b].y() - d[a].y() * d[b].x();
        if (std::abs(det) < 1e-14) continue;
        const double alpha = (v.x() * d[b].y() - v.y() * d[b].x()) / det;
        const double beta = (d[a].x() * v.y() - d[a].y() * v.x()) / det;
        if (alpha >= 0 && beta >= 0) inside = true;
      }
    }
    if (!inside) return false;
  }
  return true;
}

}  // namespace stablegrasp::grasp
