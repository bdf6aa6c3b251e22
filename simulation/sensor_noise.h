#pragma once
/// @file A depth-sensor model for synthetic scans (Kinect-like structured light).

#include "core/camera.h"
#include "core/depth_noise.h"
#include "core/image.h"
#include "core/random.h"
#include "geometry/raycaster.h"

namespace stablegrasp::simulation {

struct DepthNoiseParams {
  bool enabled{true};            ///< false: exact depth ("none" mode).
  /// Axial noise, disparity quantisation (baseline_subpixel 0: none) and the pixel jitter of
  /// where each depth sample is taken (edge noise): the Kinect v1's by default.
  core::DepthNoiseModel sensor;
  double grazing_cos{0.2};       ///< Below this |cos| of incidence a pixel may drop out ...
  double grazing_dropout{0.7};   ///< ... with this probability.
  double edge_jump{0.015};       ///< m, a depth step to a neighbour beyond this is an edge ...
  double edge_dropout{0.4};      ///< ... where the pixel drops out with this probability.
};

/// The scan a depth camera would return for `view`. Deterministic for a given generator state.
core::DepthImage ApplyDepthNoise(const geometry::RenderedView& view, const core::CameraIntrinsics& camera,
                                 const DepthNoiseParams& params, core::Rng& rng);

}  // namespace stablegrasp::simulation
