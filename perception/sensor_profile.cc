#include "perception/sensor_profile.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace stablegrasp::perception {

SensorProfile SensorProfile::Named(const std::string& name) {
  SensorProfile p;
  p.name = name;
  if (name == "kinect-v1" || name == "fit") return p;  // fit: scaled by Fit() once measured
  if (name == "realsense-d435") {
    p.sigma_0 = 0.001, p.sigma_2 = 0.0025, p.baseline_subpixel = 0.05 * 10,
    p.lateral_sigma_px = 0.5;
    return p;
  }
  if (name == "ideal") {
    p.sigma_0 = 1e-4, p.sigma_2 = 0, p.baseline_subpixel = 0, p.lateral_sigma_px = 0;
    return p;
  }
  std::string known;
  for (const std::string& n : Names()) known += (known.empty() ? "" : ", ") + n;
  throw core::InputError("unknown sensor profile '" + name + "' (known: " + known + ")");
}

std::vector<std::string> SensorProfile::Names() {
  return {"kinect-v1", "realsense-d435", "ideal", "fit"};
}

SensorProfile SensorProfile::Fit(const SensorProfile& base, double depth, double sigma,
                                 double focal_px) {
  SensorProfile p = base;
  p.name = "fit";
  const double q = base.Step(depth, focal_px);
  const double axial = std::sqrt(std::max(sigma * sigma - q * q / 12, 1e-10));
  const double model = base.sigma_0 + base.sigma_2 * (depth - 0.4) * (depth - 0.4);
  const double scale = std::clamp(axial / std::max(model, 1e-6), 0.05, 20.0);
  p.sigma_0 *= scale, p.sigma_2 *= scale;
  if (p.sigma_0 <= 0) p.sigma_0 = axial;
  return p;
}

}  // namespace stablegrasp::perception
