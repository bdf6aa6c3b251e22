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

/// One pass of SmoothedDepth: the mean of the continuous valid pixels among the 5 taps around
/// each valid pixel of `src`, along the rows or the columns. Row by row, one tap offset at a time
/// (in the order -2, -1, 1, 2, as a pixel's own loop would add them), so the loops vectorise.
/// Adds to `sum` and `count` (n pixels of a row) the taps where they are continuous: `a` holds
/// the pixels' and `b` the taps' depth, value, slope step and noise allowance.
/// Branch-free, so that it vectorises (the file is built without trapping maths); an invalid
/// pixel has depth 0 and is never taken.
struct TapRow {
  const float *z, *value, *slope, *noise;
};
void AddTap(const TapRow& a, const TapRow& b, float d, int n, float* __restrict sum,
            float* __restrict count) {
  const float* __restrict za = a.z;
  const float* __restrict zb = b.z;
  const float* __restrict vb = b.value;
  const float* __restrict sa = a.slope;
  const float* __restrict sb = b.slope;
  const float* __restrict na = a.noise;
  const float* __restrict nb = b.noise;
  for (int x = 0; x < n; ++x) {
    const float ta = d * sa[x] + na[x], tb = d * sb[x] + nb[x];
    const float tolerance = za[x] < zb[x] ? ta : tb;
    const float take =
        (za[x] > 0) & (zb[x] > 0) & (std::abs(za[x] - zb[x]) <= tolerance) ? 1.0f : 0.0f;
    sum[x] += take * vb[x];  // the values are finite: 0 x value adds nothing
    count[x] += take;
  }
}

/// One pass of SmoothedDepth: the mean of the continuous valid pixels among the 5 taps around
/// each valid pixel of `src`, along the rows or the columns; row by row, one tap offset at a time
/// in the order -2, -1, 1, 2 (as each pixel's own loop would add them).
void SmoothPass(const DepthGrid& g, const Continuity& continuous, const std::vector<float>& src,
                bool rows, std::vector<float>& dst) {
  const int W = g.width, H = g.height;
  std::vector<float> sum(static_cast<size_t>(W)), count(static_cast<size_t>(W));
  auto at = [&](std::ptrdiff_t i) {
    return TapRow{g.z.data() + i, src.data() + i, continuous.slope_step().data() + i,
                  continuous.noise_tolerance().data() + i};
  };
  for (int y = 0; y < H; ++y) {
    const std::ptrdiff_t row = static_cast<std::ptrdiff_t>(g.Index(0, y));
    for (int x = 0; x < W; ++x) sum[x] = src[row + x], count[x] = 1;
    for (const int o : {-2, -1, 1, 2}) {
      if (!rows && (y + o < 0 || y + o >= H)) continue;
      const std::ptrdiff_t step = rows ? o : static_cast<std::ptrdiff_t>(o) * W;
      const int x0 = rows ? std::max(0, -o) : 0, x1 = rows ? std::min(W, W - o) : W;
      AddTap(at(row + x0), at(row + x0 + step), static_cast<float>(std::abs(o)), x1 - x0,
             sum.data() + x0, count.data() + x0);
    }
    for (int x = 0; x < W; ++x) {
      const float mean = sum[x] / count[x];
      dst[row + x] = g.z[row + x] > 0 ? mean : 0.0f;
    }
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
