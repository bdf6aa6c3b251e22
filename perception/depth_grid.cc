#include "perception/depth_grid.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "perception/point_cloud.h"

namespace stablegrasp::perception::detail {

DepthGrid MakeDepthGrid(const core::DepthImage& depth, const core::CameraIntrinsics& k) {
  CheckDepthSize(depth, k);
  DepthGrid g;
  g.width = k.width, g.height = k.height;
  g.focal = 0.5 * (k.fx + k.fy);
  g.camera = k;
  const size_t n = static_cast<size_t>(g.width) * g.height;
  g.z.assign(n, 0.0f), g.valid.assign(n, 0), g.rays.resize(n);
  const bool distorted = k.distorted();
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) {
      const size_t i = g.Index(x, y);
      const float z = depth.data[i];
      g.rays[i] =
          distorted ? k.Ray({x, y}) : Eigen::Vector3d((x - k.cx) / k.fx, (y - k.cy) / k.fy, 1.0);
      if (std::isfinite(z) && z > 0) g.z[i] = z, g.valid[i] = 1, ++g.count;
    }
  return g;
}

void DepthGrid::ToCell(const core::Pose& X) {
  X_CK = X;
  P.assign(size(), Eigen::Vector3d::Zero());
  for (size_t i = 0; i < size(); ++i)
    if (valid[i]) P[i] = X_CK * (static_cast<double>(z[i]) * rays[i]);
}

Continuity::Continuity(const DepthGrid& g, const SensorProfile& sensor, double max_slope_deg)
    : grid_(&g), slope_step_(g.size(), 0.0f), noise_tol_(g.size(), 0.0f) {
  const double slope = std::tan(max_slope_deg * std::numbers::pi / 180);
  for (size_t i = 0; i < g.size(); ++i) {
    if (!g.valid[i]) continue;
    const double z = g.z[i];
    slope_step_[i] = static_cast<float>(z / g.focal * slope);
    noise_tol_[i] = static_cast<float>(4 * sensor.Sigma(z, g.focal) + sensor.Step(z, g.focal));
  }
}

int LabelUnreached(const DepthGrid& g, const Continuity& continuous,
                   const std::vector<uint8_t>& member, std::vector<int>& label, int next) {
  auto unreached = [&](size_t i) { return member[i] && label[i] < 0; };
  size_t first = 0;
  while (first < g.size() && !unreached(first)) ++first;
  if (first == g.size()) return next;
  UnionFind uf(static_cast<int>(g.size()));
  UniteContinuous(g, continuous, uf, unreached);
  std::vector<int> id(g.size(), -1);
  for (size_t i = 0; i < g.size(); ++i) {
    if (!unreached(i)) continue;
    int& r = id[static_cast<size_t>(uf.Find(static_cast<int>(i)))];
    if (r < 0) r = next++;
    label[i] = r;
  }
  return next;
}

namespace {

/// One pass of SmoothedDepth: the mean of the continuous valid pixels among the 5 taps `step`
/// apart (1: along the rows, width: along the columns) around each valid pixel of `src`.
void SmoothPass(const DepthGrid& g, const Continuity& continuous, const std::vector<float>& src,
                bool rows, std::vector<float>& dst) {
  const int W = g.width, H = g.height;
  const std::ptrdiff_t step = rows ? 1 : W;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const size_t i = g.Index(x, y);
      if (!g.valid[i]) {
        dst[i] = 0;
        continue;
      }
      const int at = rows ? x : y, n = rows ? W : H;
      float s = src[i];
      int c = 1;
      for (int o = std::max(-2, -at); o <= std::min(2, n - 1 - at); ++o) {
        const size_t j = static_cast<size_t>(static_cast<std::ptrdiff_t>(i) + o * step);
        if (o == 0 || !g.valid[j] || !continuous(i, j, std::abs(o))) continue;
        s += src[j], ++c;
      }
      dst[i] = s / static_cast<float>(c);
    }
}

}  // namespace

std::vector<float> SmoothedDepth(const DepthGrid& g, const Continuity& continuous) {
  std::vector<float> tmp(g.size(), 0.0f), zs(g.size(), 0.0f);
  SmoothPass(g, continuous, g.z, true, tmp);
  SmoothPass(g, continuous, tmp, false, zs);
  return zs;
}

}  // namespace stablegrasp::perception::detail
