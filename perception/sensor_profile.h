#pragma once
/// @file The depth noise a consumer of real scans allows for, as a named profile: what
/// segmentation's thresholds and registration's likelihood assume about the sensor.

#include <string>
#include <vector>

#include "core/depth_noise.h"

namespace stablegrasp::perception {

/// The depth noise a consumer of real scans allows for (core::DepthNoiseModel), as a named
/// profile.
struct SensorProfile : core::DepthNoiseModel {
  std::string name{"kinect-v1"};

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
