#pragma once
/// @file The models a dataset command registers against: a BOP models folder read and prepared
/// once, with what is wrong with it as warnings, and where the model library is cached.

#include <string>
#include <vector>

#include "geometry/model.h"

namespace stablegrasp::registration {

/// The model library's cache (ModelLibrary's cache_dir): $XDG_CACHE_HOME/stablegrasp, else
/// $HOME/.cache/stablegrasp, else "" (no cache).
std::string DefaultCacheDir();

/// The models of a BOP models folder, prepared for registration and planning.
struct LoadedModels {
  std::vector<geometry::PreparedModel> prepared;
  std::vector<int> ids;  ///< BOP obj_id of each.
  /// A model that failed to load or has no stable resting pose (left out), and what
  /// models_info.json holds that is not used: one line each, for the user.
  std::vector<std::string> warnings;
};
/// @throws core::InputError when no model is usable.
LoadedModels LoadModels(const std::string& models_dir);

/// Warnings for models whose size is far from what the scans show: a mesh under 5 mm or over 2 m
/// across (a file in metres read as millimetres, or the reverse), each naming the model.
std::vector<std::string> ModelScaleWarnings(const LoadedModels& models);

}  // namespace stablegrasp::registration
