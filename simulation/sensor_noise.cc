#include "simulation/sensor_noise.h"

#include <algorithm>
#include <cmath>

namespace stablegrasp::simulation {

core::DepthImage ApplyDepthNoise(const geometry::RenderedView& view, const core::CameraIntrinsics& k,
                                 const DepthNoiseParams& p, core::Rng& rng) {
  const core::DepthImage& in = view.depth;
  if (!p.enabled) return in;
  core::DepthImage out(in.width, in.height, 0.0f);
  for (int y = 0; y < in.height; ++y) {
    for (int x = 0; x < in.width; ++x) {
      // Lateral noise: the sample comes from a jittered pixel.
      const int sx = std::clamp(
          x + static_cast<int>(std::lround(p.sensor.lateral_sigma_px * rng.Normal())), 0, in.width - 1);
      const int sy = std::clamp(
          y + static_cast<int>(std::lround(p.sensor.lateral_sigma_px * rng.Normal())), 0, in.height - 1);
      const double z = in.at(sx, sy);
      const double u_drop = rng.Uniform(), u_edge = rng.Uniform(), noise = rng.Normal();
      if (z <= 0) continue;
      if (view.cos_incidence.at(sx, sy) < p.grazing_cos && u_drop < p.grazing_dropout) continue;
      bool edge = false;
      for (const auto& [dx, dy] :
           {std::pair{1, 0}, std::pair{-1, 0}, std::pair{0, 1}, std::pair{0, -1}}) {
        const int nx = sx + dx, ny = sy + dy;
        if (nx < 0 || ny < 0 || nx >= in.width || ny >= in.height) continue;
        const double zn = in.at(nx, ny);
        if (zn <= 0 || std::abs(zn - z) > p.edge_jump) edge = true;
      }
      if (edge && u_edge < p.edge_dropout) continue;
      double zn = z + p.sensor.Axial(z) * noise;
      if (p.sensor.baseline_subpixel > 0) {
        const double step = p.sensor.Step(z, k.fx);
        zn = step * std::round(zn / step);
      }
      out.at(x, y) = static_cast<float>(std::max(zn, 0.0));
    }
  }
  return out;
}

}  // namespace stablegrasp::simulation
