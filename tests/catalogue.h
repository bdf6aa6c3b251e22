#pragma once
// The generator's whole product catalogue, prepared once per test or benchmark program.

#include <vector>

#include "geometry/model.h"
#include "simulation/scene.h"

namespace stablegrasp::testing {

inline const std::vector<geometry::PreparedModel>& Catalogue() {
  static const std::vector<geometry::PreparedModel> models = simulation::PrepareCatalogue("all");
  return models;
}

}  // namespace stablegrasp::testing
