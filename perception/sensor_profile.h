#pragma once
/// @file The depth noise a consumer of real scans allows for, as a named profile: what
/// segmentation's thresholds and registration's likelihood assume about the sensor.

#include <cmath>
#include <string>
#include <vector>

namespace stablegrasp::perception {

/// Axial noise sigma(z) = sigma_0 + sigma_2 (z - 0.4 m)^2 (Nguyen et al. 2012 for the Kinect),
/// plus the disparity quantisation of a structured-light or stereo sensor, step z^2 / (f b s)
/// (f focal length in pixels, b baseline, s disparity sub-pixel steps), plus lateral jitter.
struct SensorProfile {
  std::string name{"kinect-v1"};
  double sigma_0{0.0012};         ///< m.
  double sigma_2{0.0019};         ///< m / m^2.
  double baseline_subpixel{0.6};  ///< m, b x s (0: no quantisation).
  double lateral_sigma_px{0.5};   ///< Pixel jitter of where a sample is taken (edges).

  /// The quantisation step at depth z (m), 0 without quantisation. (Inline: it is evaluated per
  /// pixel.)
  double Step(double z, double focal_px) const {
    return baseline_subpixel > 0 ? z * z / (focal_px * baseline_subpixel) : 0.0;
  }
  /// Standard deviation of a sample at depth z: axial noise and quantisation (step / sqrt 12).
  double Sigma(double z, double focal_px) const {
    const double axial = sigma_0 + sigma_2 * (z - 0.4) * (z - 0.4);
    const double q = Step(z, focal_px);
    return std::sqrt(axial * axial + q * q / 12);
  }

  /// Probability that a sample comes from its own pixel along one image axis (the lateral jitter,
  /// rounded, is 0); a neighbour on either side takes half of the rest.
  double LateralCentreWeight() const;

  /// "kinect-v1" (Kinect v1 / Xtion: Nguyen's model, b = 75 mm, 1/8 px), "realsense-d435"
  /// (active stereo: b = 50 mm, about 1/10 px subpixel at 0.5 m, 1 mm + 2.5 mm / m^2), "ideal"
  /// (a tenth of a millimetre, no quantisation), "fit" (kinect-v1, for Fit() to scale once the
  /// noise is measured). @throws core::InputError for another name.
  static SensorProfile Named(const std::string& name);
  static std::vector<std::string> Names();  ///< The names Named() takes.

  /// The profile `base` with its axial noise scaled so that sigma at `depth` equals the measured
  /// `sigma` (e.g. the support plane's residuals: "fit"); quantisation kept.
  static SensorProfile Fit(const SensorProfile& base, double depth, double sigma, double focal_px);
};

}  // namespace stablegrasp::perception
