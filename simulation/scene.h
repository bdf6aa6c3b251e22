#pragma once
/// @file Synthetic conveyor scenes: products in stable resting poses on a belt with side rails, an
/// AprilTag board printed on the belt, a camera above; and their rendering (depth, grey, masks).

#include <string>
#include <vector>

#include "core/camera.h"
#include "core/image.h"
#include "core/random.h"
#include "datasets/scene_data.h"
#include "geometry/model.h"
#include "simulation/pile.h"
#include "simulation/products.h"
#include "simulation/sensor_noise.h"

namespace stablegrasp::simulation {

/// ProductCatalogue(set), every model prepared.
std::vector<geometry::PreparedModel> PrepareCatalogue(const std::string& set);

struct SceneParams {
  int min_objects{1};
  int max_objects{6};
  double clutter{0};  ///< 0..1: probability that a product is pushed against another one.
  std::string camera{"640x480"};
  bool distortion{false};                   ///< Mild radial/tangential lens distortion.
  double min_height{0.6}, max_height{1.0};  ///< m, camera above the belt.
  double max_tilt_deg{15};                  ///< Optical axis against the vertical.
  double min_gap{0.004};                    ///< m, between separated products' footprints.
  int max_tries{400};                       ///< Placement attempts per product.
  geometry::Belt belt;
  double tag_size{0.05};
  double gray_blur_px{0.6};  ///< Gaussian optical blur of the grey image (sigma, pixels); 0 = none.
  double gray_noise{2.0};    ///< Grey-level sensor noise (sigma, 0..255 scale).
  /// > 0: a pile of this many products dropped into a bin (pile.bin) on the belt instead of
  /// products placed on it (min_objects, max_objects and clutter unused).
  int pile{0};
  PileParams pile_physics;  ///< The bin and the physics of a pile (its `objects` is `pile`).
};

/// Draws a scene. @throws core::InputError when the products cannot be placed after bounded
/// retries, a pile does not settle (DropPile), or the camera ranges never see the belt.
datasets::Scene ComposeScene(const std::vector<geometry::PreparedModel>& models, const SceneParams& params,
                   core::Rng& rng);

/// Renders depth (Embree), the grey image (2 x 2 supersampled, uneven light, noise) and masks.
datasets::SceneFrame RenderScene(const datasets::Scene& scene,
                                 const std::vector<geometry::PreparedModel>& models,
                       const DepthNoiseParams& noise, core::Rng& rng, double gray_blur_px = 0.6,
                       double gray_noise = 2.0);

}  // namespace stablegrasp::simulation
