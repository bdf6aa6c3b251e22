// libFuzzer target: mesh import (Assimp) and our checks after it, as `plan --mesh` runs them.
// The first byte picks the file's extension (STL, PLY, OBJ, OFF); the rest is the file.
#include <cstdint>

#include "core/error.h"
#include "geometry/mass_properties.h"
#include "datasets/mesh_io.h"
#include "geometry/mesh_topology.h"
#include "tests/fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace stablegrasp;
  if (size < 1) return 0;
  static const char* kExt[] = {".stl", ".ply", ".obj", ".off"};
  const auto path = fuzz::Scratch() / (std::string("mesh") + kExt[data[0] % 4]);
  fuzz::WriteFile(path, data + 1, size - 1);
  try {
    const core::TriangleMesh mesh = datasets::LoadMesh(path.string());
    geometry::CheckTopology(mesh);
    const core::TriangleMesh outward = geometry::OrientOutward(mesh);
    geometry::ComputeMassProperties(outward);
  } catch (const core::InputError&) {  // the defined result for a bad mesh
  }
  return 0;
}
