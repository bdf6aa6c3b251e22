#pragma once
/// @file A depth-sensor model for synthetic scans (Kinect-like structured light).

#include "core/camera.h"
#include "core/image.h"
#include "core/random.h"
#include "datasets/raycaster.h"

namespace stablegrasp::datasets {

struct DepthNoiseParams {
  bool enabled{true};            ///< false: exact depth ("none" mode).
  double lateral_sigma_px{0.5};  ///< Pixel jitter of where each depth sample is taken (edge noise).
  double grazing_cos{0.2};       ///< Below this |cos| of incidence a pixel may drop out ...
  double grazing_dropout{0.7};   ///< ... with this probability.
  double edge_jump{0.015};       ///< m, a depth step to a neighbour beyond this is an edge ...
  double edge_dropout{0.4};      ///< ... where the pixel drops out with this probability.
  bool quantize{true};           ///< Disparity quantisation (step z^2 / (f b subpixel)).
  double baseline{0.075};        ///< m, projector-camera baseline.
  double subpixel{8};            ///< Disparity sub-pixel steps.
};

/// Axial noise sigma of Nguyen et al. (2012), m: 1.2 mm + 1.9 mm * (z - 0.4 m)^2.
double AxialSigma(double z);
/// Quantisation step of the disparity at depth z (m).
double QuantizationStep(double z, double focal_px, const DepthNoiseParams& params);

/// Standard deviation of a depth sample at depth z: axial noise and quantisation (step / sqrt 12).
double DepthSigma(double z, double focal_px, const DepthNoiseParams& params);
/// Probability that a sample comes from its own pixel along one image axis (the lateral jitter,
/// rounded, is 0); a neighbour on either side takes half of the rest (jitters of 2 px neglected).
double LateralCentreWeight(const DepthNoiseParams& params);

/// The scan a depth camera would return for `view`. Deterministic for a given generator state.
core::DepthImage ApplyDepthNoise(const RenderedView& view, const core::CameraIntrinsics& camera,
                                 const DepthNoiseParams& params, core::Rng& rng);

}  // namespace stablegrasp::datasets
