#include "datasets/sensor_noise.h"

#include <algorithm>
#include <cmath>

namespace stablegrasp::datasets {

double AxialSigma(double z) { return 0.0012 + 0.0019 * (z - 0.4) * (z - 0.4); }

double QuantizationStep(double z, double focal_px, const DepthNoiseParams& p) {
  return z * z / (focal_px * p.baseline * p.subpixel);
}

double DepthSigma(double z, double focal_px, const DepthNoiseParams& p) {
  const double axial = AxialSigma(z);
  const double step = p.quantize ? QuantizationStep(z, focal_px, p) : 0.0;
  return std::sqrt(axial * axial + step * step / 12);
}

double LateralCentreWeight(const DepthNoiseParams& p) {
  if (p.lateral_sigma_px <= 0) return 1;
  return std::erf(0.5 / (p.lateral_sigma_px * std::sqrt(2.0)));  // P(|jitter| < 0.5 px)
}

core::DepthImage ApplyDepthNoise(const RenderedView& view, const core::CameraIntrinsics& k,
                                 const DepthNoiseParams& p, core::Rng& rng) {
  const core::DepthImage& in = view.depth;
  if (!p.enabled) return in;
  core::DepthImage out(in.width, in.height, 0.0f);
  for (int y = 0; y < in.height; ++y) {
    for (int x = 0; x < in.width; ++x) {
      // Lateral noise: the sample comes from a jittered pixel.
      const int sx = std::clamp(
          x + static_cast<int>(std::lround(p.lateral_sigma_px * rng.Normal())), 0, in.width - 1);
      const int sy = std::clamp(
          y + static_cast<int>(std::lround(p.lateral_sigma_px * rng.Normal())), 0, in.height - 1);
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
      double zn = z + AxialSigma(z) * noise;
      if (p.quantize) {
        const double step = QuantizationStep(z, k.fx, p);
        zn = step * std::round(zn / step);
      }
      out.at(x, y) = static_cast<float>(std::max(zn, 0.0));
    }
  }
  return out;
}

}  // namespace stablegrasp::datasets
