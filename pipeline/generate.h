#pragma once
/// @file `stablegrasp generate`: synthetic conveyor datasets in the BOP layout.

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "datasets/mesh_io.h"
#include "simulation/scene.h"
#include "simulation/sensor_noise.h"

namespace stablegrasp::pipeline {

struct GenerateParams {
  std::string out_dir;
  int scenes{10};
  uint64_t seed{1};
  /// "closures", "random", "all" or CAD files (read in `unit`), in any mix.
  std::vector<std::string> products{"all"};
  datasets::LengthUnit unit{datasets::LengthUnit::kMillimetre};
  simulation::SceneParams scene;
  simulation::DepthNoiseParams noise;  ///< noise.enabled = false is the "none" mode.
  std::string split{"test"};
  /// Also write the true camera pose as BOP's cam_R_w2c / cam_t_w2c (an oracle, marked so in
  /// scene_cell.json): off, so that no cell frame comes from the truth unless asked.
  bool world_pose{false};
};

struct GenerateResult {
  int scenes{0};
  int models{0};
  double seconds{0};
};

/// Loads the models and writes `scenes` scenes; the same parameters give byte-identical files.
/// Everything is written to a sibling temporary folder that is renamed to out_dir only when
/// complete, so a failed run never leaves a dataset that looks complete.
/// @throws core::InputError for bad parameters, unreadable CAD files, an existing non-empty
///         out_dir, or scenes that cannot be composed.
GenerateResult GenerateDataset(const GenerateParams& params,
                               const std::function<void(int done, int total)>& progress = {});

/// The models GenerateDataset would use, prepared (resting poses computed).
std::vector<geometry::PreparedModel> LoadProductModels(const std::vector<std::string>& products,
                                                       datasets::LengthUnit unit);

}  // namespace stablegrasp::pipeline
