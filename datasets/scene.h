#pragma once
/// @file Synthetic conveyor scenes: products in stable resting poses on a belt with side rails, an
/// AprilTag board printed on the belt, a camera above; and their rendering (depth, grey, masks).

#include <string>
#include <vector>

#include "core/camera.h"
#include "core/image.h"
#include "core/random.h"
#include "datasets/products.h"
#include "datasets/resting_poses.h"
#include "datasets/sensor_noise.h"
#include "datasets/tag_board.h"

namespace stablegrasp::datasets {

/// The belt lies in the cell's z = 0 plane, centred on the origin, running along x.
struct Belt {
  double width{0.40};        ///< m, across (y).
  double length{1.20};       ///< m, along (x).
  double rail_height{0.03};  ///< m, side rails above the belt surface.
  double rail_width{0.02};   ///< m.
  double floor_depth{0.75};  ///< m, floor below the belt surface.
};

/// A product model prepared once: mesh, centre of mass, resting poses (those equivalent under the
/// model's symmetry merged into one, with their summed probability).
struct PreparedModel {
  ProductModel model;
  Eigen::Vector3d center_of_mass{Eigen::Vector3d::Zero()};
  std::vector<RestingPose> resting_poses;
};
/// @throws core::InputError when a model has no stable resting pose (a flat or open mesh).
PreparedModel PrepareModel(ProductModel model);
/// ProductCatalogue(set), every model prepared.
std::vector<PreparedModel> PrepareCatalogue(const std::string& set);

struct SceneObject {
  int model{0};         ///< Index into the model list.
  int resting_pose{0};  ///< Index into the model's resting poses.
  core::Pose X_CO{core::Pose::Identity()};
};

struct Scene {
  Belt belt;
  TagBoard board;
  core::CameraIntrinsics camera;
  core::Pose X_CK{core::Pose::Identity()};  ///< Camera in the cell.
  std::vector<SceneObject> objects;
};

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
  Belt belt;
  double tag_size{0.05};
  double gray_blur_px{0.6};  ///< Gaussian optical blur of the grey image (sigma, pixels); 0 = none.
  double gray_noise{2.0};    ///< Grey-level sensor noise (sigma, 0..255 scale).
};

/// Draws a scene. @throws core::InputError when the products cannot be placed after bounded
/// retries, or when the camera ranges never see the belt.
Scene ComposeScene(const std::vector<PreparedModel>& models, const SceneParams& params,
                   core::Rng& rng);

/// Everything rendered for one scene view.
struct SceneFrame {
  core::DepthImage depth_true;               ///< m, exact.
  core::DepthImage depth;                    ///< m, with the sensor model (or exact).
  core::GrayImage gray;                      ///< Grey image with the tag board.
  core::LabelImage labels;                   ///< Object index per pixel, -1 elsewhere.
  std::vector<int> px_count_all;             ///< Pixels of each object rendered alone.
  std::vector<std::array<int, 4>> bbox_obj;  ///< x, y, w, h of each object rendered alone.
};

/// Renders depth (Embree), the grey image (2 x 2 supersampled, uneven light, noise) and masks.
SceneFrame RenderScene(const Scene& scene, const std::vector<PreparedModel>& models,
                       const DepthNoiseParams& noise, core::Rng& rng, double gray_blur_px = 0.6,
                       double gray_noise = 2.0);

/// The belt, rails and floor as meshes in the cell frame (geometry ids 0..3 of RenderScene).
std::vector<core::TriangleMesh> BeltMeshes(const Belt& belt);

}  // namespace stablegrasp::datasets
