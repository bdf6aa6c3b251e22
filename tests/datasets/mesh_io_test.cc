#include "datasets/mesh_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "core/error.h"
#include "geometry/mass_properties.h"
#include "geometry/mesh_topology.h"
#include "simulation/products.h"
#include "tests/test_util.h"
#include "geometry/primitives.h"

namespace stablegrasp::datasets {
// Tests of the readers beside the geometry and the simulator that make their inputs.
using namespace stablegrasp::geometry;    // NOLINT
using namespace stablegrasp::simulation;  // NOLINT

namespace {

using testing::TempDir;

// A 20 x 30 x 40 mm box written by hand in ASCII STL (independent of our writer).
std::string AsciiStlBox() {
  const core::TriangleMesh box = MakeBox({20, 30, 40});
  std::string s = "solid box\n";
  for (int f = 0; f < box.faces.cols(); ++f) {
    s += " facet normal 0 0 0\n  outer loop\n";
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d v = box.vertices.col(box.faces(k, f));
      s += "   vertex " + std::to_string(v.x()) + " " + std::to_string(v.y()) + " " +
           std::to_string(v.z()) + "\n";
    }
    s += "  endloop\n endfacet\n";
  }
  return s + "endsolid box\n";
}

TEST(MeshIo, ReadsEveryFormatAsTheSameClosedBox) {
  TempDir dir;
  const core::TriangleMesh box = MakeBox({0.02, 0.03, 0.04});
  std::vector<std::string> files = {dir.Write("ascii.stl", AsciiStlBox())};
  for (const char* ext : {"binary.stl", "box.ply", "box.obj", "box.off"}) {
    files.push_back(dir.File(ext));
    SaveMesh(files.back(), box, LengthUnit::kMillimetre);
  }
  for (const auto& f : files) {
    SCOPED_TRACE(f);
    const core::TriangleMesh m = LoadMesh(f, LengthUnit::kMillimetre);
    EXPECT_EQ(m.vertices.cols(), 8);  // STL triangles welded back to 8 corners
    EXPECT_EQ(m.faces.cols(), 12);
    EXPECT_TRUE(CheckTopology(m).closed());
    EXPECT_NEAR(std::abs(ComputeMassProperties(m).volume), 0.02 * 0.03 * 0.04, 1e-12);
  }
}

TEST(MeshIo, UnitScalesToMetres) {
  TempDir dir;
  SaveMesh(dir.File("b.stl"), MakeBox({2, 3, 4}), LengthUnit::kMetre);  // written in metres
  EXPECT_NEAR(LoadMesh(dir.File("b.stl"), LengthUnit::kMetre).vertices.row(0).maxCoeff(), 1.0,
              1e-6);
  EXPECT_NEAR(LoadMesh(dir.File("b.stl"), LengthUnit::kMillimetre).vertices.row(0).maxCoeff(), 1e-3,
              1e-9);
  EXPECT_EQ(ParseLengthUnit("mm"), LengthUnit::kMillimetre);
  EXPECT_THROW(ParseLengthUnit("inch"), core::InputError);
}

std::string BinaryStl(const std::vector<float>& coords) {
  std::string s(80, ' ');
  const uint32_t n = static_cast<uint32_t>(coords.size() / 9);
  s.append(reinterpret_cast<const char*>(&n), 4);
  for (uint32_t t = 0; t < n; ++t) {
    const float normal[3] = {0, 0, 1};
    s.append(reinterpret_cast<const char*>(normal), 12);
    s.append(reinterpret_cast<const char*>(&coords[9 * t]), 36);
    s.append(2, '\0');
  }
  return s;
}

TEST(MeshIo, BrokenFilesGiveClearErrors) {
  TempDir dir;
  auto expect_error = [](const std::string& path, const std::string& fragment) {
    try {
      LoadMesh(path);
      ADD_FAILURE() << "no error for " << path;
    } catch (const core::InputError& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  expect_error(dir.File("missing.stl"), "does not exist");
  expect_error(dir.Write("empty.stl", ""), "empty");
  const std::string good = BinaryStl({0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1});
  expect_error(dir.Write("truncated.stl", good.substr(0, good.size() - 20)), "cannot read");
  std::string garbage(4096, '\0');
  for (size_t i = 0; i < garbage.size(); ++i) garbage[i] = static_cast<char>((i * 7919u) % 251u);
  expect_error(dir.Write("garbage.stl", garbage), "cannot read");
  expect_error(dir.Write("garbage.obj", garbage), "mesh");
  expect_error(dir.Write("garbage.ply", garbage), "does not begin with the line \"ply\"");
  const float nan = std::numeric_limits<float>::quiet_NaN();
  expect_error(dir.Write("nan.stl", BinaryStl({0, 0, 0, 1, 0, 0, nan, 1, 0})), "non-finite");
  expect_error(
      dir.Write("points.ply",
                "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                "property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n"),
      "");
  EXPECT_THROW(LoadMesh(dir.File("")), core::InputError);  // a directory
}

}  // namespace
}  // namespace stablegrasp::datasets
