#include "core/polygon2d.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>

namespace stablegrasp::core {
namespace {

double Cross(const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return (a - o).x() * (b - o).y() - (a - o).y() * (b - o).x();
}

double DistanceToSegment(const Eigen::Vector2d& p, const Eigen::Vector2d& a,
                         const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

}  // namespace

std::vector<int> ConvexHull2D(std::span<const Eigen::Vector2d> pts) {
  const int n = static_cast<int>(pts.size());
  std::vector<int> idx(static_cast<size_t>(n));
  std::iota(idx.begin(), idx.end(), 0);
  std::sort(idx.begin(), idx.end(), [&](int a, int b) {
    return pts[a].x() < pts[b].x() || (pts[a].x() == pts[b].x() && pts[a].y() < pts[b].y());
  });
  if (n < 3) return idx;
  std::vector<int> hull(2 * static_cast<size_t>(n));
  int k = 0;
  for (int i = 0; i < n; ++i) {  // lower chain
    while (k >= 2 && Cross(pts[hull[k - 2]], pts[hull[k - 1]], pts[idx[i]]) <= 0) --k;
    hull[k++] = idx[i];
  }
  for (int i = n - 2, t = k + 1; i >= 0; --i) {  // upper chain
    while (k >= t && Cross(pts[hull[k - 2]], pts[hull[k - 1]], pts[idx[i]]) <= 0) --k;
    hull[k++] = idx[i];
  }
  hull.resize(static_cast<size_t>(std::max(k - 1, 1)));
  return hull;
}

double StaticStabilityMargin(std::span<const Eigen::Vector2d> contacts,
                             const Eigen::Vector2d& com) {
  const std::vector<int> hull = ConvexHull2D(contacts);
  const int h = static_cast<int>(hull.size());
  if (h == 0) return -std::numeric_limits<double>::infinity();
  if (h < 3) {  // degenerate: a point or a segment has no inside
    const auto& a = contacts[hull.front()];
    const auto& b = contacts[hull.back()];
    return -DistanceToSegment(com, a, b);
  }
  bool inside = true;
  double min_edge = std::numeric_limits<double>::infinity();
  double min_seg = std::numeric_limits<double>::infinity();
  for (int i = 0; i < h; ++i) {
    const auto& a = contacts[hull[i]];
    const auto& b = contacts[hull[(i + 1) % h]];
    const double len = (b - a).norm();
    const double signed_dist = Cross(a, b, com) / len;  // > 0 on the inner (left) side
    if (signed_dist < 0) inside = false;
    min_edge = std::min(min_edge, signed_dist);
    min_seg = std::min(min_seg, DistanceToSegment(com, a, b));
  }
  return inside ? min_edge : -min_seg;
}

}  // namespace stablegrasp::core
