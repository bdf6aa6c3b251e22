#include "perception/support_relations.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>

namespace stablegrasp::perception {
namespace {

/// m: neighbouring pixels of two segments closer than this in space touch.
constexpr double kTouch = 0.008;

/// A percentile (0..1) of each segment's heights.
std::vector<double> HeightPercentile(const core::Image<int32_t>& labels, int count,
                                     const std::vector<float>& height, double q) {
  std::vector<std::vector<float>> h(static_cast<size_t>(count));
  for (size_t i = 0; i < labels.data.size(); ++i)
    if (labels.data[i] > 0) h[static_cast<size_t>(labels.data[i] - 1)].push_back(height[i]);
  std::vector<double> out(static_cast<size_t>(count), 0.0);
  for (size_t s = 0; s < h.size(); ++s) {
    if (h[s].empty()) continue;
    const auto k = static_cast<std::ptrdiff_t>(q * static_cast<double>(h[s].size() - 1));
    std::nth_element(h[s].begin(), h[s].begin() + k, h[s].end());
    out[s] = h[s][static_cast<size_t>(k)];
  }
  return out;
}

/// Whether the segment `label` faces up at pixel (x, y): the normal of its own points 3 pixels
/// either side (one side where the other is not its) within max_tilt of `up`.
bool FacesUp(const core::Image<int32_t>& labels, const std::vector<Eigen::Vector3d>& P, int x,
             int y, const Eigen::Vector3d& up, double cos_max) {
  const int label = labels.at(x, y), W = labels.width, H = labels.height;
  auto diff = [&](int dx, int dy, Eigen::Vector3d* t) {
    auto at = [&](int s) {
      const int xx = x + s * dx, yy = y + s * dy;
      return xx >= 0 && yy >= 0 && xx < W && yy < H && labels.at(xx, yy) == label
                 ? static_cast<size_t>(yy) * W + xx
                 : static_cast<size_t>(-1);
    };
    const size_t i = static_cast<size_t>(y) * W + x, a = at(3), b = at(-3);
    if (a == static_cast<size_t>(-1) && b == static_cast<size_t>(-1)) return false;
    *t = P[a == static_cast<size_t>(-1) ? i : a] - P[b == static_cast<size_t>(-1) ? i : b];
    return true;
  };
  Eigen::Vector3d u, v;
  if (!diff(1, 0, &u) || !diff(0, 1, &v)) return false;
  const Eigen::Vector3d n = u.cross(v);
  return n.norm() > 0 && std::abs(n.normalized().dot(up)) >= cos_max;
}

/// Per ordered pair (a, b): border pixel pairs, and those where a rests on b's up-facing surface.
struct Contacts {
  std::map<std::pair<int, int>, int> border, resting;
};

Contacts CountContacts(const core::Image<int32_t>& labels, const std::vector<Eigen::Vector3d>& P,
                       const std::vector<float>& height, const std::vector<double>& low,
                       const std::vector<double>& median, const Eigen::Vector3d& up,
                       const SupportParams& p) {
  const double cos_max = std::cos(p.max_support_tilt_deg * std::numbers::pi / 180);
  Contacts c;
  const int W = labels.width, H = labels.height;
  // Pixel i of segment a next to pixel j of segment b: does a rest on b there?
  auto visit = [&](int la, int lb, size_t j, int xj, int yj) {
    const std::pair<int, int> key{la - 1, lb - 1};
    ++c.border[key];
    const auto a = static_cast<size_t>(la - 1);
    if (median[a] >= height[j] + p.min_rise && low[a] >= height[j] - p.bottom_tolerance &&
        FacesUp(labels, P, xj, yj, up, cos_max))
      ++c.resting[key];
  };
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const int la = labels.at(x, y);
      if (la <= 0) continue;
      for (const auto& [dx, dy] : {std::pair{1, 0}, {0, 1}, {1, 1}, {-1, 1}}) {
        const int xx = x + dx, yy = y + dy;
        if (xx < 0 || xx >= W || yy >= H) continue;
        const int lb = labels.at(xx, yy);
        const size_t i = static_cast<size_t>(y) * W + x, j = static_cast<size_t>(yy) * W + xx;
        if (lb <= 0 || lb == la || (P[i] - P[j]).norm() > kTouch) continue;
        visit(la, lb, j, xx, yy);
        visit(lb, la, i, x, y);
      }
    }
  return c;
}

/// Layers: 0 for a segment resting on nothing, else 1 + its supports' highest; a cycle (left by
/// noise) stops at the segments already on the path.
int LayerOf(int s, std::vector<SegmentSupport>& out, std::vector<int>& state) {
  if (state[static_cast<size_t>(s)] == 2) return out[static_cast<size_t>(s)].layer;
  if (state[static_cast<size_t>(s)] == 1) return -1;  // on the path: a cycle
  state[static_cast<size_t>(s)] = 1;
  int layer = 0;
  for (int b : out[static_cast<size_t>(s)].rests_on) {
    const int l = LayerOf(b, out, state);
    if (l >= 0) layer = std::max(layer, l + 1);
  }
  state[static_cast<size_t>(s)] = 2;
  return out[static_cast<size_t>(s)].layer = layer;
}

}  // namespace

std::vector<SegmentSupport> SupportRelations(const core::Image<int32_t>& labels, int count,
                                             const std::vector<Eigen::Vector3d>& P,
                                             const std::vector<float>& height,
                                             const Eigen::Vector3d& up, double plane_rms,
                                             const SupportParams& p) {
  std::vector<SegmentSupport> out(static_cast<size_t>(count));
  const std::vector<double> low = HeightPercentile(labels, count, height, 0.02);
  const std::vector<double> median = HeightPercentile(labels, count, height, 0.5);
  for (int s = 0; s < count; ++s)
    out[static_cast<size_t>(s)].on_plane =
        low[static_cast<size_t>(s)] <= std::max(p.plane_contact, 3 * plane_rms);
  const Contacts c = CountContacts(labels, P, height, low, median, up, p);
  std::vector<std::vector<std::pair<int, int>>> under(static_cast<size_t>(count));
  for (const auto& [ab, n] : c.resting) {
    const auto [a, b] = ab;
    const auto back = c.resting.find({b, a});
    const bool stronger = back == c.resting.end() || n > back->second ||
                          (n == back->second && a < b);
    if (stronger && n >= p.min_contact_pixels && n >= p.min_contact_share * c.border.at(ab))
      under[static_cast<size_t>(a)].push_back({n, b});
  }
  for (int s = 0; s < count; ++s) {
    auto& u = under[static_cast<size_t>(s)];
    std::sort(u.begin(), u.end(), [](const auto& x, const auto& y) {
      return x.first != y.first ? x.first > y.first : x.second < y.second;
    });
    for (const auto& [n, b] : u) {
      out[static_cast<size_t>(s)].rests_on.push_back(b);
      out[static_cast<size_t>(b)].top = false;
    }
  }
  std::vector<int> state(static_cast<size_t>(count), 0);
  for (int s = 0; s < count; ++s) LayerOf(s, out, state);
  return out;
}

}  // namespace stablegrasp::perception
