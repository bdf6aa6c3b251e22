// What the fuzzers found (tests/fuzz/regressions/ holds the inputs; scripts/fuzz.sh runs the
// targets over them too), each a defined error now.

#include <gtest/gtest.h>

#include <fstream>

#include "core/error.h"
#include "datasets/bop.h"
#include "datasets/mesh_io.h"
#include "datasets/products.h"
#include "tests/test_util.h"

namespace stablegrasp::datasets {
namespace {

std::string Regression(const std::string& name) {
  std::ifstream f(std::string(STABLEGRASP_SOURCE_DIR) + "/tests/fuzz/regressions/" + name,
                  std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

// Assimp 5.2's PLY reader looped forever on a header without end_header.
TEST(FuzzRegressions, APlyHeaderWithoutEndHeaderIsAnErrorNotAHang) {
  testing::TempDir dir;
  const std::string ply = dir.Write(
      "m.ply",
      "ply\nformat ascii 1.0\ncomment s12\nproperty list uchar int vertex_indices\nend_h%ader\n"
      "-20 -15 -10\n20 -15 -10\n-20 15 -10\n3 0 1 2\n");
  testing::ExpectThrowContaining<core::InputError>([&] { LoadMesh(ply); }, "end_header");
}

// Assimp's Triangulate step aborted (ai_assert) on this PLY; the triangulation is ours now.
TEST(FuzzRegressions, APlyThatAbortedAssimpsTriangulationIsReadOrRefused) {
  testing::TempDir dir;
  const std::string bytes = Regression("fuzz_mesh-triangulate-assert");
  ASSERT_GT(bytes.size(), 1u);
  const std::string ply = dir.Write("m.ply", bytes.substr(1));  // the first byte picked .ply
  try {
    const core::TriangleMesh mesh = LoadMesh(ply);
    EXPECT_GT(mesh.faces.cols(), 0);
  } catch (const core::InputError&) {
  }
}

// A continuous symmetry without its axis threw nlohmann's exception, not an input error (the
// dataset command exited 4, internal error).
TEST(FuzzRegressions, ASymmetryWithoutAxisIsAMalformedModelsInfo) {
  testing::TempDir dir;
  WriteBopModels(dir.File("ds"), {PrepareModel({"box", MakeBox({0.02, 0.03, 0.04}), {}})});
  dir.Write("ds/models/models_info.json", R"({"1": {"symmetries_continuous": [{"offset": [0, 0, 0]}]}})");
  testing::ExpectThrowContaining<core::InputError>([&] { ReadBopModels(dir.File("ds/models")); },
                                                   "models_info.json");
}

}  // namespace
}  // namespace stablegrasp::datasets
