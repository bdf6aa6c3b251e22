#pragma once
/// @file The depth sensor's noise, one model for both sides: the simulator adds it to its renders
/// (simulation/sensor_noise.h) and inference allows for it (perception/sensor_profile.h).

#include <cmath>

namespace stablegrasp::core {

/// Axial noise sigma(z) = sigma_0 + sigma_2 (z - 0.4 m)^2 (Nguyen et al. 2012 for the Kinect),
/// plus the disparity quantisation of a structured-light or stereo sensor, step z^2 / (f b s)
/// (f focal length in pixels, b baseline, s disparity sub-pixel steps), plus lateral jitter.
/// The defaults are the Kinect v1's (b = 75 mm, 1/8 px).
struct DepthNoiseModel {
  double sigma_0{0.0012};         ///< m.
  double sigma_2{0.0019};         ///< m / m^2.
  double baseline_subpixel{0.6};  ///< m, b x s (0: no quantisation).
  double lateral_sigma_px{0.5};   ///< Pixel jitter of where a sample is taken (edges).

  /// The axial noise's standard deviation at depth z (m), quantisation aside.
  double Axial(double z) const { return sigma_0 + sigma_2 * (z - 0.4) * (z - 0.4); }
  /// The quantisation step at depth z (m), 0 without quantisation.
  double Step(double z, double focal_px) const {
    return baseline_subpixel > 0 ? z * z / (focal_px * baseline_subpixel) : 0.0;
  }
  /// Standard deviation of a sample at depth z: axial noise and quantisation (step / sqrt 12).
  double Sigma(double z, double focal_px) const {
    const double axial = Axial(z);
    const double q = Step(z, focal_px);
    return std::sqrt(axial * axial + q * q / 12);
  }
  /// Probability that a sample comes from its own pixel along one image axis (the lateral jitter,
  /// rounded, is 0); a neighbour on either side takes half of the rest.
  double LateralCentreWeight() const {
    if (lateral_sigma_px <= 0) return 1;
    return std::erf(0.5 / (lateral_sigma_px * std::sqrt(2.0)));  // P(|jitter| < 0.5 px)
  }
};

}  // namespace stablegrasp::core
