#include "perception/depth_grid.h"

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

std::vector<float> SmoothedDepth(const DepthGrid& g, const Continuity& continuous) {
  const int W = g.width, H = g.height;
  std::vector<float> zs = g.z, tmp(g.size(), 0.0f);
  for (int pass = 0; pass < 2; ++pass) {
    const int step = pass == 0 ? 1 : W;
    const std::vector<float>& src = pass == 0 ? g.z : tmp;
    std::vector<float>& dst = pass == 0 ? tmp : zs;
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const size_t i = g.Index(x, y);
        if (!g.valid[i]) {
          dst[i] = 0;
          continue;
        }
        double s = 0;
        int c = 0;
        for (int o = -2; o <= 2; ++o) {
          const int xx = pass == 0 ? x + o : x, yy = pass == 0 ? y : y + o;
          if (xx < 0 || yy < 0 || xx >= W || yy >= H) continue;
          const size_t j = i + static_cast<std::ptrdiff_t>(o) * step;
          if (!g.valid[j] || !continuous(i, j, std::abs(o))) continue;
          s += src[j], ++c;
        }
        dst[i] = static_cast<float>(s / c);
      }
  }
  return zs;
}

}  // namespace stablegrasp::perception::detail
