#include "registration/model_loader.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "core/error.h"
#include "datasets/bop.h"

namespace stablegrasp::registration {

namespace fs = std::filesystem;

std::string DefaultCacheDir() {
  if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg != nullptr && *xdg != 0)
    return (fs::path(xdg) / "stablegrasp").string();
  if (const char* home = std::getenv("HOME"); home != nullptr && *home != 0)
    return (fs::path(home) / ".cache" / "stablegrasp").string();
  return {};
}

LoadedModels LoadModels(const std::string& dir) {
  LoadedModels out;
  std::vector<std::string> unreadable, notes;
  auto models = datasets::ReadBopModels(dir, &unreadable, &notes);
  for (const std::string& why : unreadable)
    out.warnings.push_back("model skipped (its products will be unknown): " + why);
  for (const std::string& why : notes) out.warnings.push_back(why);
  for (auto& [id, model] : models) {
    try {
      out.prepared.push_back(geometry::PrepareModel(std::move(model)));
      out.ids.push_back(id);
    } catch (const core::InputError& e) {
      out.warnings.push_back("model " + std::to_string(id) + " skipped: " + e.what());
    }
  }
  core::ThrowInputErrorUnless(!out.prepared.empty(), "no usable model in '" + dir + "'");
  return out;
}

std::vector<std::string> ModelScaleWarnings(const LoadedModels& models) {
  std::vector<std::string> out;
  for (size_t i = 0; i < models.prepared.size(); ++i) {
    const core::TriangleMesh& m = models.prepared[i].model.mesh;
    const double size = (m.vertices.rowwise().maxCoeff() - m.vertices.rowwise().minCoeff()).norm();
    if (size < 0.005 || size > 2.0) {
      char buf[300];
      std::snprintf(buf, sizeof(buf),
                    "model %d (%s) is %.4g m across: are its file's units right (BOP models "
                    "are in mm)?",
                    models.ids[i], models.prepared[i].model.name.c_str(), size);
      out.push_back(buf);
    }
  }
  return out;
}

}  // namespace stablegrasp::registration
