// What the fuzzers found (tests/fuzz/regressions/ holds the inputs; scripts/fuzz.sh runs the
// targets over them too), each a defined error now.

#include <gtest/gtest.h>

#include <fstream>

#include "core/error.h"
#include "datasets/bop.h"
#include "datasets/mesh_io.h"
#include "simulation/products.h"
#include "tests/fuzz/fuzz_util.h"
#include "tests/test_util.h"
#include "geometry/primitives.h"

namespace stablegrasp::datasets {
// Tests of the readers beside the geometry and the simulator that make their inputs.
using namespace stablegrasp::geometry;    // NOLINT
using namespace stablegrasp::simulation;  // NOLINT

namespace {

std::string Regression(const std::string& name) {
  return testing::ReadBytes(std::string(STABLEGRASP_SOURCE_DIR) + "/tests/fuzz/regressions/" +
                            name);
}

// Assimp 5.2's PLY reader looped forever on a header without end_header.
TEST(FuzzRegressions, APlyHeaderWithoutEndHeaderIsAnErrorNotAHang) {
  testing::TempDir dir;
  const std::string ply = dir.Write(
      "m.ply",
      "ply\nformat ascii 1.0\ncomment s12\nelement face 1\nproperty list uchar int vertex_indices\n"
      "end_h%ader\n-20 -15 -10\n20 -15 -10\n-20 15 -10\n3 0 1 2\n");
  testing::ExpectThrowContaining<core::InputError>([&] { LoadMesh(ply); },
                                                   "malformed header line 6");
  const std::string cut = dir.Write("c.ply", "ply\nformat ascii 1.0\nelement vertex 3\n");
  testing::ExpectThrowContaining<core::InputError>([&] { LoadMesh(cut); }, "no end_header");
  // ... nor on one whose end_header runs on into another byte than the line's end (our reader
  // refuses its header at an earlier line now).
  const std::string bytes = Regression("fuzz_mesh-end-header-without-newline");
  ASSERT_GT(bytes.size(), 1u);
  const std::string run_on = dir.Write("r.ply", bytes.substr(1));  // the first byte picked .ply
  testing::ExpectThrowContaining<core::InputError>([&] { LoadMesh(run_on); }, "malformed header");
}

// A mistyped property line ("propeytf rloat z") made Assimp allocate 9 GB for a 400-byte PLY
// (11 GB resident, still running after 60 s); the header is checked line by line first.
TEST(FuzzRegressions, APlyHeaderLineThatIsNoPlyIsRefusedBeforeAssimp) {
  testing::TempDir dir;
  const std::string bytes = Regression("fuzz_mesh-ply-property-typo-9gb");
  ASSERT_GT(bytes.size(), 1u);
  const std::string ply = dir.Write("m.ply", bytes.substr(1));
  testing::ExpectThrowContaining<core::InputError>([&] { LoadMesh(ply); }, "malformed header line");
  // Our own PLY (types, lists, comments) passes the same check.
  const std::string good = dir.File("box.ply");
  SaveMesh(good, MakeBox({0.02, 0.03, 0.04}));
  EXPECT_EQ(LoadMesh(good).faces.cols(), 12);
}

// Assimp's PLY reader takes "pLy" for its signature and then read without end (10 s, a timeout
// of tests/fuzz/fuzz_mesh): a .ply file, or one with any case of the signature, must begin "ply".
TEST(FuzzRegressions, APlySignatureInAnotherCaseIsRefusedNotAHang) {
  testing::TempDir dir;
  const std::string bytes = Regression("fuzz_mesh-mixed-case-ply-magic");
  ASSERT_GT(bytes.size(), 1u);
  const std::string ply = dir.Write("m.ply", bytes.substr(1));  // the first byte picked .ply
  testing::ExpectThrowContaining<core::InputError>([&] { LoadMesh(ply); }, "does not begin");
  const std::string named = dir.Write("m.stl", bytes.substr(1));
  testing::ExpectThrowContaining<core::InputError>([&] { LoadMesh(named); }, "does not begin");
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

// A face's vertex index of 10^100 (a run of 1s) was refused, but its message cast the value to
// int64, which is undefined for it (UBSan in fuzz_mesh, 2026-12-21, a new machine's first CI run
// of the fixed-seed fuzz): the message prints the number as it was read.
TEST(FuzzRegressions, AVertexIndexPastInt64IsRefusedWithItsValue) {
  testing::TempDir dir;
  const std::string bytes = Regression("fuzz_mesh-ply-vertex-index-past-int64");
  ASSERT_GT(bytes.size(), 1u);
  const std::string ply = dir.Write("m.ply", bytes.substr(1));  // the first byte picked .ply
  testing::ExpectThrowContaining<core::InputError>([&] { LoadMesh(ply); },
                                                   "has the vertex index 1.1111111111111111e+");
}

// An OBJ naming material libraries (a device, another file): the mesh is read all the same,
// and Assimp opens no file but the mesh's own (datasets/mesh_io.cc, OnlyThisFile).
TEST(FuzzRegressions, AMeshReadsNoOtherFile) {
  testing::TempDir dir;
  const std::string tri =
      "v 0 0 0\nv 10 0 0\nv 0 10 0\nv 0 0 10\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n";
  for (const std::string& lib :
       std::vector<std::string>{"/dev/stdin", "/dev/zero", dir.File("other.mtl")}) {
    dir.Write("other.mtl", "newmtl secret\nKd 1 0 0\n");
    const std::string obj = dir.Write("m.obj", "mtllib " + lib + "\nusemtl secret\n" + tri);
    const core::TriangleMesh mesh = LoadMesh(obj);  // returns (reading stdin would block)
    EXPECT_EQ(mesh.faces.cols(), 4) << lib;
  }
}

// A continuous symmetry without its axis threw nlohmann's exception, not an input error (the
// dataset command exited 4, internal error).
TEST(FuzzRegressions, ASymmetryWithoutAxisIsAMalformedModelsInfo) {
  testing::TempDir dir;
  WriteBopModels(dir.File("ds"), {PrepareModel({"box", MakeBox({0.02, 0.03, 0.04}), {}})});
  dir.Write("ds/models/models_info.json",
            R"({"1": {"symmetries_continuous": [{"offset": [0, 0, 0]}]}})");
  testing::ExpectThrowContaining<core::InputError>([&] { ReadBopModels(dir.File("ds/models")); },
                                                   "models_info.json");
}

// tests/fuzz/fuzz_scene's input unpacked into DIR/000000, as the target does.
std::string UnpackScene(const std::string& bytes, testing::TempDir& dir) {
  fuzz::UnpackScene(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(),
                    dir.File("000000"));
  return dir.File("000000");
}

// operator[] on a const json with a missing key is undefined behaviour: a camera entry with a
// width but no height, or a scene_cell.json object without X_CO, read freed or foreign memory
// (ASan: heap-use-after-free, heap-buffer-overflow in json::at). Both are input errors now.
TEST(FuzzRegressions, AMissingKeyInASceneFileIsAnInputError) {
  {
    testing::TempDir dir;
    const std::string scene =
        UnpackScene(Regression("fuzz_scene-camera-width-without-height"), dir);
    testing::ExpectThrowContaining<core::InputError>([&] { ReadBopScene(scene, 0); },
                                                     "does not match the intrinsics");
  }
  testing::TempDir dir;
  const std::string scene = UnpackScene(Regression("fuzz_scene-cell-object-without-X_CO"), dir);
  EXPECT_NO_THROW(ReadBopScene(scene, 0));  // the image itself is whole
  testing::ExpectThrowContaining<core::InputError>([&] { ReadBopGroundTruth(scene, 0); },
                                                   "malformed ground truth");
}

}  // namespace
}  // namespace stablegrasp::datasets
