// Our PLY and OFF readers against Assimp's (the independent reference) on whole files: ascii and
// binary PLY of both byte orders with properties and elements we read past, OFF with its
// keywords, comments and polygons, and the real models in ../shared/real when they are there.
// Then the files Assimp's readers allocated gigabytes for, which ours refuse from what they hold.
#include "datasets/polygon_files.h"

#include <assimp/scene.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <assimp/Importer.hpp>
#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "datasets/mesh_io.h"
#include "simulation/products.h"
#include "tests/test_util.h"
#include "geometry/primitives.h"

namespace stablegrasp::datasets {
// Tests of the readers beside the geometry and the simulator that make their inputs.
using namespace stablegrasp::geometry;    // NOLINT
using namespace stablegrasp::simulation;  // NOLINT

namespace {

using Triangle = std::array<float, 9>;

// Every polygon fanned into triangles, each written from its smallest corner (which keeps its
// orientation), sorted: equal lists are the same surface, however the vertices are numbered.
std::vector<Triangle> Triangles(const PolygonSoup& soup) {
  std::vector<Triangle> out;
  size_t begin = 0;
  for (const size_t end : soup.polygon_ends) {
    for (size_t k = begin + 1; k + 1 < end; ++k) {
      std::array<std::array<float, 3>, 3> c = {soup.positions.at(soup.corners[begin]),
                                               soup.positions.at(soup.corners[k]),
                                               soup.positions.at(soup.corners[k + 1])};
      std::rotate(c.begin(), std::min_element(c.begin(), c.end()), c.end());
      Triangle t;
      for (int i = 0; i < 9; ++i)
        t[static_cast<size_t>(i)] = c[static_cast<size_t>(i / 3)][static_cast<size_t>(i % 3)];
      out.push_back(t);
    }
    begin = end;
  }
  std::sort(out.begin(), out.end());
  return out;
}

PolygonSoup AssimpSoup(const std::string& path) {
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFile(path, 0);
  EXPECT_NE(scene, nullptr) << path << ": " << importer.GetErrorString();
  PolygonSoup soup;
  if (scene == nullptr) return soup;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* mesh = scene->mMeshes[m];
    const auto base = static_cast<uint32_t>(soup.positions.size());
    for (unsigned v = 0; v < mesh->mNumVertices; ++v)
      soup.positions.push_back({mesh->mVertices[v].x, mesh->mVertices[v].y, mesh->mVertices[v].z});
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      for (unsigned k = 0; k < mesh->mFaces[f].mNumIndices; ++k)
        soup.corners.push_back(base + mesh->mFaces[f].mIndices[k]);
      soup.polygon_ends.push_back(soup.corners.size());
    }
  }
  return soup;
}

PolygonSoup Ours(const std::string& path) {
  const std::string bytes = testing::ReadBytes(path);
  const std::string ext = std::filesystem::path(path).extension().string();
  return LooksLikePly(bytes, ext) ? ReadPly(path, bytes) : ReadOff(path, bytes);
}

// Assimp's ascii number parser (fast_atof) is not correctly rounded: its floats may differ from
// ours (std::from_chars) in the last bits.
bool Same(const std::vector<Triangle>& a, const std::vector<Triangle>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    for (size_t k = 0; k < 9; ++k)
      if (std::abs(a[i][k] - b[i][k]) > 1e-6f * std::max(1.f, std::abs(a[i][k]))) return false;
  return true;
}

void ExpectSameAsAssimp(const std::string& path, size_t triangles) {
  const std::vector<Triangle> ours = Triangles(Ours(path)), theirs = Triangles(AssimpSoup(path));
  EXPECT_EQ(ours.size(), triangles) << path;
  EXPECT_TRUE(Same(ours, theirs)) << path << ": " << ours.size() << " vs " << theirs.size();
}

template <typename T>
void Put(std::string& s, T value, bool big_endian) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, &value, sizeof(T));
  if (big_endian != (std::endian::native == std::endian::big)) std::reverse(b, b + sizeof(T));
  s.append(reinterpret_cast<const char*>(b), sizeof(T));
}

// A box with quads for sides, written in binary: extra vertex properties (normals, colours), a
// texture-coordinate list on each face, and an element after the faces, all to be read past.
std::string BinaryPly(bool big_endian, bool doubles) {
  const core::TriangleMesh box = MakeBox({20, 30, 40});
  const std::string real = doubles ? "double" : "float";
  std::string s =
      "ply\nformat " + std::string(big_endian ? "binary_big_endian" : "binary_little_endian") +
      " 1.0\ncomment made by polygon_files_test\nelement vertex " +
      std::to_string(box.vertices.cols()) + "\nproperty " + real + " x\nproperty " + real +
      " y\nproperty " + real +
      " z\nproperty float nx\nproperty float ny\nproperty float nz\nproperty uchar red\n"
      "property uchar green\nproperty uchar blue\nelement face 6\n"
      "property list uchar int vertex_indices\nproperty list uchar float texcoord\n"
      "element edge 2\nproperty int vertex1\nproperty int vertex2\nend_header\n";
  for (int v = 0; v < box.vertices.cols(); ++v) {
    for (int k = 0; k < 3; ++k) {
      if (doubles)
        Put<double>(s, box.vertices(k, v), big_endian);
      else
        Put<float>(s, static_cast<float>(box.vertices(k, v)), big_endian);
    }
    for (int k = 0; k < 3; ++k) Put<float>(s, 0.5f, big_endian);
    for (int k = 0; k < 3; ++k) Put<uint8_t>(s, static_cast<uint8_t>(40 * k + v), big_endian);
  }
  // Triangles 2f and 2f+1 of MakeBox share an edge, p -> q in the first and q -> p in the
  // second: the quad p w q r (w the second's third corner, r the first's) has both outlines.
  for (int f = 0; f < 6; ++f) {
    const Eigen::Vector3i t = box.faces.col(2 * f), u = box.faces.col(2 * f + 1);
    std::vector<int> polygon;
    for (int i = 0; i < 3 && polygon.empty(); ++i)
      for (int j = 0; j < 3; ++j)
        if (u[j] == t[(i + 1) % 3] && u[(j + 1) % 3] == t[i])
          polygon = {t[i], u[(j + 2) % 3], t[(i + 1) % 3], t[(i + 2) % 3]};
    EXPECT_EQ(polygon.size(), 4u) << "MakeBox's triangles " << 2 * f << " and " << 2 * f + 1;
    Put<uint8_t>(s, static_cast<uint8_t>(polygon.size()), big_endian);
    for (int i : polygon) Put<int32_t>(s, i, big_endian);
    Put<uint8_t>(s, 2, big_endian);
    Put<float>(s, 0.25f, big_endian);
    Put<float>(s, 0.75f, big_endian);
  }
  for (int e = 0; e < 2; ++e) {
    Put<int32_t>(s, e, big_endian);
    Put<int32_t>(s, e + 1, big_endian);
  }
  return s;
}

TEST(PolygonFiles, PlyReadsAsAssimpReadsIt) {
  testing::TempDir dir;
  const std::string ascii = dir.File("cylinder.ply");
  SaveMesh(ascii, MakeCylinder(0.02, 0.05, 24));
  ExpectSameAsAssimp(ascii, 4 * 24);
  for (const bool big_endian : {false, true})
    for (const bool doubles : {false, true}) {
      const std::string name =
          std::string(big_endian ? "big" : "little") + (doubles ? "_double" : "_float") + ".ply";
      const std::string path = dir.Write(name, BinaryPly(big_endian, doubles));
      const std::vector<Triangle> ours = Triangles(Ours(path));
      EXPECT_EQ(ours.size(), 12u) << path;
      EXPECT_TRUE(Same(ours, Triangles(AssimpSoup(path)))) << path;
      const core::TriangleMesh mesh = LoadMesh(path);  // and in the same place as a box
      EXPECT_EQ(mesh.faces.cols(), 12);
      EXPECT_NEAR(mesh.vertices.row(2).maxCoeff(), 0.020, 1e-9);
    }
}

TEST(PolygonFiles, OffReadsAsAssimpReadsIt) {
  testing::TempDir dir;
  const std::string written = dir.File("sphere.off");
  SaveMesh(written, MakeIcosphere(0.02, 2));
  ExpectSameAsAssimp(written, 320);
  // A unit cube of quads, with comments, the counts on the keyword's line, colours on each
  // vertex and face, in the variants of the keyword.
  const std::string vertices = "0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1\n";
  const std::string quads =
      "4 0 3 2 1\n4 4 5 6 7  # top\n4 0 1 5 4\n4 1 2 6 5\n4 2 3 7 6\n4 3 0 4 7\n";
  ExpectSameAsAssimp(dir.Write("a.off", "OFF\n# a cube\n\n8 6 12\n" + vertices + quads), 12);
  ExpectSameAsAssimp(dir.Write("b.off", "OFF 8 6 12\n" + vertices + quads), 12);
  ExpectSameAsAssimp(dir.Write("c.off", "8 6 12\n" + vertices + quads), 12);
  std::string coloured;
  for (size_t at = 0, n; (n = vertices.find('\n', at)) != std::string::npos; at = n + 1)
    coloured += vertices.substr(at, n - at) + " 0.5 0.5 0.5 1\n";
  ExpectSameAsAssimp(dir.Write("d.off", "COFF\n8 6 12\n" + coloured + quads), 12);
  std::string doubled;  // 4OFF: every coordinate times 2, and w = 2
  for (size_t at = 0, n; (n = vertices.find('\n', at)) != std::string::npos; at = n + 1) {
    std::string line = vertices.substr(at, n - at);
    for (char& c : line)
      if (c == '1') c = '2';
    doubled += line + " 2\n";
  }
  const std::vector<Triangle> cube = Triangles(Ours(dir.File("a.off")));
  EXPECT_TRUE(Same(Triangles(Ours(dir.Write("e.off", "4OFF\n8 6 12\n" + doubled + quads))), cube));
}

TEST(PolygonFiles, TheRealModelsReadAsAssimpReadsThem) {
  const std::filesystem::path models =
      std::filesystem::path(STABLEGRASP_SOURCE_DIR) / "../shared/real/ycbv-629/models";
  if (!std::filesystem::is_directory(models)) GTEST_SKIP() << models << " is not there";
  int read = 0;
  for (const auto& entry : std::filesystem::directory_iterator(models)) {
    if (entry.path().extension() != ".ply") continue;
    const PolygonSoup soup = AssimpSoup(entry.path().string());
    ExpectSameAsAssimp(entry.path().string(), Triangles(soup).size());
    ++read;
  }
  EXPECT_GT(read, 0);
}

// What tests/fuzz/fuzz_mesh found: counts that Assimp 5.2 allocated for before reading (1.6 GB
// for this OFF, 3.6 GB for the PLY, 17 GB for a list length of 2^31 - 1). Ours read what is
// there and say where the file ends; the messages are ours, not Assimp's.
TEST(PolygonFiles, CountsTheFileDoesNotHoldAreRefusedFromWhatItHolds) {
  testing::TempDir dir;
  auto refused = [&](const std::string& name, const std::string& bytes, const std::string& part) {
    testing::ExpectThrowContaining<core::InputError>([&] { LoadMesh(dir.Write(name, bytes)); },
                                                     part);
  };
  const std::string tri = "0 0 0\n1 0 0\n0 1 0\n";
  refused("big.off", "OFF\n100000000 100000000 0\n" + tri + "3 0 1 2\n",
          "of its 100000000 vertices");
  const std::string head =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face ";
  const std::string list = "\nproperty list uchar int vertex_indices\nend_header\n";
  refused("faces.ply", head + "300000000" + list + tri + "3 0 1 2\n",
          "element 'face' 1 of 300000000");
  refused("length.ply", head + "1" + list + tri + "2147483647 0 1 2\n", "ends inside a list");
  std::string binary =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\n"
      "property list uint int vertex_indices\nend_header\n";
  for (const float c : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f}) Put<float>(binary, c, false);
  Put<uint32_t>(binary, 0x7fffffff, false);
  for (const int32_t i : {0, 1, 2}) Put<int32_t>(binary, i, false);
  refused("length_binary.ply", binary, "ends inside a list");
  // The same files with the counts they hold are read.
  EXPECT_EQ(LoadMesh(dir.Write("ok.off", "OFF\n3 1 0\n" + tri + "3 0 1 2\n")).faces.cols(), 1);
  EXPECT_EQ(LoadMesh(dir.Write("ok.ply", head + "1" + list + tri + "3 0 1 2\n")).faces.cols(), 1);
  // Other defects, each named.
  refused("noprops.ply",
          "ply\nformat ascii 1.0\nelement thing 4000000000\nelement vertex 3\n"
          "property float x\nproperty float y\nproperty float z\nend_header\n" +
              tri,
          "without properties");
  refused("negative.ply",
          head + "1\nproperty list char int vertex_indices\nend_header\n" + tri + "-3 0 1 2\n",
          "list length");
  refused("noxyz.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n",
          "without the properties x, y and z");
  refused("twice.ply", "ply\nformat ascii 1.0\nformat ascii 1.0\nend_header\n",
          "malformed header line 3");
  refused("binary.off", "OFF BINARY\n3 1 0\n", "binary OFF");
  refused("dim.off", "nOFF 4\n3 1 0\n", "dimension '4'");
  refused("word.off", "OFF\n3 1 0\n0 0 zero\n", "vertex line");
  refused("index.off", "OFF\n3 1 0\n" + tri + "3 0 1 7\n", "naming vertex 7 of 3");
}

}  // namespace
}  // namespace stablegrasp::datasets
