#include "datasets/mesh_io.h"

#include <assimp/DefaultIOSystem.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <array>
#include <assimp/Importer.hpp>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <unordered_map>
#include <vector>

#include "core/error.h"
#include "datasets/limits.h"
#include "datasets/polygon_files.h"

namespace stablegrasp::datasets {
namespace {

using core::InputError;

struct FloatKey {
  std::array<uint32_t, 3> bits;
  bool operator==(const FloatKey&) const = default;
};
struct FloatKeyHash {
  size_t operator()(const FloatKey& k) const {
    uint64_t h = 1469598103934665603ull;
    for (uint32_t b : k.bits) h = (h ^ b) * 1099511628211ull;
    return static_cast<size_t>(h);
  }
};

FloatKey KeyOf(const aiVector3D& v) {
  FloatKey k{};
  // +0.0f so that -0.0 and 0.0 weld together.
  const float c[3] = {v.x + 0.0f, v.y + 0.0f, v.z + 0.0f};
  std::memcpy(k.bits.data(), c, sizeof(c));
  return k;
}

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

}  // namespace

LengthUnit ParseLengthUnit(const std::string& text) {
  if (text == "mm") return LengthUnit::kMillimetre;
  if (text == "m") return LengthUnit::kMetre;
  throw InputError("unknown length unit '" + text + "': use mm or m");
}

double MetresPerUnit(LengthUnit unit) { return unit == LengthUnit::kMillimetre ? 1e-3 : 1.0; }

namespace {

/// Assimp's file access limited to the mesh file itself: formats that name other files (an OBJ's
/// mtllib, ...) may not open them, so a mesh from outside reads no other file (a device, a
/// secret) and depends on nothing beside it; we use no materials.
class OnlyThisFile : public Assimp::DefaultIOSystem {
 public:
  explicit OnlyThisFile(const std::string& path) : allowed_(Canonical(path)) {}
  bool Exists(const char* file) const override {
    return Canonical(file) == allowed_ && Assimp::DefaultIOSystem::Exists(file);
  }
  Assimp::IOStream* Open(const char* file, const char* mode = "rb") override {
    if (Canonical(file) != allowed_ || std::string(mode).find_first_of("wa+") != std::string::npos)
      return nullptr;
    return Assimp::DefaultIOSystem::Open(file, mode);
  }

 private:
  static std::string Canonical(const std::string& p) {
    std::error_code ec;
    const auto c = std::filesystem::weakly_canonical(p, ec);
    return ec ? p : c.string();
  }
  std::string allowed_;
};

/// The soup welded (bit-identical positions become one vertex), scaled by `scale`, its polygons
/// fanned into triangles; points, lines and triangles that became degenerate are dropped.
core::TriangleMesh Triangulate(const std::string& path, const PolygonSoup& soup, double scale,
                               const ReadLimits& limits) {
  std::unordered_map<FloatKey, int, FloatKeyHash> index_of;
  std::vector<Eigen::Vector3d> vertices;
  std::vector<int> remap(soup.positions.size());
  for (size_t v = 0; v < soup.positions.size(); ++v) {
    const auto& q = soup.positions[v];
    const aiVector3D p(q[0], q[1], q[2]);
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
      throw InputError("mesh file '" + path + "' has a non-finite coordinate at vertex " +
                       std::to_string(v));
    }
    auto [it, inserted] = index_of.try_emplace(KeyOf(p), static_cast<int>(vertices.size()));
    if (inserted) vertices.emplace_back(scale * p.x, scale * p.y, scale * p.z);
    remap[v] = it->second;
  }
  std::vector<Eigen::Vector3i> faces;
  size_t begin = 0;
  for (const size_t end : soup.polygon_ends) {
    const uint32_t* corner = soup.corners.data() + begin;
    const size_t n = end - begin;
    begin = end;
    if (n < 3) continue;  // points and lines
    for (size_t k = 0; k < n; ++k)
      if (corner[k] >= soup.positions.size())
        throw InputError("mesh file '" + path + "' has a face naming vertex " +
                         std::to_string(corner[k]) + " of " +
                         std::to_string(soup.positions.size()));
    for (size_t k = 1; k + 1 < n; ++k) {  // a fan over the polygon
      const Eigen::Vector3i tri(remap[corner[0]], remap[corner[k]], remap[corner[k + 1]]);
      if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2]) continue;  // degenerate
      faces.push_back(tri);
      if (static_cast<int64_t>(faces.size()) > limits.max_triangles)
        throw InputError("mesh file '" + path + "' has more than " +
                         std::to_string(limits.max_triangles) +
                         " triangles, the limit (--max-triangles)");
    }
  }
  if (faces.empty()) throw InputError("mesh file '" + path + "' holds no triangles");

  core::TriangleMesh out;
  out.vertices.resize(3, static_cast<Eigen::Index>(vertices.size()));
  for (size_t i = 0; i < vertices.size(); ++i)
    out.vertices.col(static_cast<Eigen::Index>(i)) = vertices[i];
  out.faces.resize(3, static_cast<Eigen::Index>(faces.size()));
  for (size_t i = 0; i < faces.size(); ++i) out.faces.col(static_cast<Eigen::Index>(i)) = faces[i];
  return out;
}

}  // namespace

core::TriangleMesh LoadMesh(const std::string& path, LengthUnit unit) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError("mesh file '" + path + "' does not exist");
  if (fs::is_directory(path, ec)) throw InputError("mesh path '" + path + "' is a directory");
  const auto file_bytes = fs::file_size(path, ec);
  if (file_bytes == 0) throw InputError("mesh file '" + path + "' is empty");
  const ReadLimits limits = GetReadLimits();
  if (static_cast<int64_t>(file_bytes) > limits.max_mesh_bytes)
    throw InputError("mesh file '" + path + "' is " + std::to_string(file_bytes >> 20) +
                     " MiB, more than the limit of " + std::to_string(limits.max_mesh_bytes >> 20) +
                     " MiB");
  // The first 84 bytes: the signature (PLY, OFF) and a binary STL's triangle count.
  std::string head(84, '\0');
  {
    std::ifstream f(path, std::ios::binary);
    f.read(head.data(), static_cast<std::streamsize>(head.size()));
    head.resize(static_cast<size_t>(f.gcount()));
  }
  const std::string ext = Lower(fs::path(path).extension().string());
  // PLY and OFF are read by our own readers (datasets/polygon_files.h): Assimp 5.2's allocate
  // what a file declares. What Assimp would take for either (its signatures, in any case) goes
  // there too.
  if (LooksLikePly(head, ext) || LooksLikeOff(head, ext)) {
    std::ifstream f(path, std::ios::binary);
    std::string bytes(static_cast<size_t>(file_bytes), '\0');
    if (!f.read(bytes.data(), static_cast<std::streamsize>(bytes.size())))
      throw InputError("cannot read mesh file '" + path + "'");
    const PolygonSoup soup = LooksLikePly(head, ext) ? ReadPly(path, bytes) : ReadOff(path, bytes);
    return Triangulate(path, soup, MetresPerUnit(unit), limits);
  }
  // A binary STL says how many triangles it holds at byte 80: refused before Assimp reads it.
  if (head.size() == 84 && head.compare(0, 5, "solid") != 0) {
    uint32_t count = 0;
    std::memcpy(&count, head.data() + 80, 4);
    if (static_cast<int64_t>(count) > limits.max_triangles &&
        static_cast<int64_t>(file_bytes) >= 84 + 50LL * count)
      throw InputError("mesh file '" + path + "' has " + std::to_string(count) +
                       " triangles, more than the limit of " +
                       std::to_string(limits.max_triangles) + " (--max-triangles)");
  }

  // Only Assimp's import and its validation: its post-processing steps assert (abort) on some
  // malformed files (Triangulate on a PLY, found by tests/fuzz/fuzz_mesh), so the node
  // transforms and the triangulation of polygons (a fan) are ours, with every index checked.
  Assimp::Importer importer;
  importer.SetIOHandler(new OnlyThisFile(path));  // the importer owns it
  const aiScene* scene = importer.ReadFile(path, aiProcess_ValidateDataStructure);
  if (scene == nullptr) {
    throw InputError("cannot read mesh '" + path + "': " + importer.GetErrorString());
  }
  if ((scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE) != 0 || scene->mNumMeshes == 0) {
    throw InputError("mesh file '" + path + "' holds no triangles");
  }
  // Every mesh a node places, with the node's transform (PreTransformVertices' meaning); a file
  // without nodes places each mesh once, untransformed.
  std::vector<std::pair<unsigned, aiMatrix4x4>> placed;
  if (scene->mRootNode == nullptr) {
    for (unsigned m = 0; m < scene->mNumMeshes; ++m) placed.emplace_back(m, aiMatrix4x4());
  } else {
    std::vector<std::pair<const aiNode*, aiMatrix4x4>> stack{
        {scene->mRootNode, scene->mRootNode->mTransformation}};
    size_t visited = 0;
    while (!stack.empty()) {
      const auto [node, T] = stack.back();
      stack.pop_back();
      if (++visited > 1'000'000) throw InputError("mesh file '" + path + "' has too many nodes");
      for (unsigned i = 0; i < node->mNumMeshes; ++i) {
        if (node->mMeshes[i] >= scene->mNumMeshes)
          throw InputError("mesh file '" + path + "' has a node naming a mesh it does not hold");
        placed.emplace_back(node->mMeshes[i], T);
      }
      for (unsigned c = 0; c < node->mNumChildren; ++c)
        stack.emplace_back(node->mChildren[c], T * node->mChildren[c]->mTransformation);
    }
  }

  // Assimp's meshes, placed, into one soup; each face's indices checked against its own mesh.
  PolygonSoup soup;
  for (const auto& [m, T] : placed) {
    const aiMesh* mesh = scene->mMeshes[m];
    const auto base = static_cast<uint32_t>(soup.positions.size());
    for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
      const aiVector3D p = T * mesh->mVertices[v];
      soup.positions.push_back({p.x, p.y, p.z});
    }
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      for (unsigned k = 0; k < face.mNumIndices; ++k) {
        if (face.mIndices[k] >= mesh->mNumVertices)
          throw InputError("mesh file '" + path + "' has a face naming vertex " +
                           std::to_string(face.mIndices[k]) + " of " +
                           std::to_string(mesh->mNumVertices));
        soup.corners.push_back(base + face.mIndices[k]);
      }
      soup.polygon_ends.push_back(soup.corners.size());
    }
  }
  return Triangulate(path, soup, MetresPerUnit(unit), limits);
}

void SaveMesh(const std::string& path, const core::TriangleMesh& mesh, LengthUnit unit) {
  const std::string ext = Lower(std::filesystem::path(path).extension().string());
  const double s = 1.0 / MetresPerUnit(unit);
  const auto nv = mesh.vertices.cols();
  const auto nf = mesh.faces.cols();
  if (ext != ".stl" && ext != ".ply" && ext != ".obj" && ext != ".off")
    throw InputError("unknown mesh extension '" + ext + "' for '" + path +
                     "': use .stl, .ply, .obj or .off");
  // Written beside and renamed: a killed export leaves no half mesh under the real name.
  const std::string partial = path + ".partial";
  std::ofstream out(partial, std::ios::binary);
  if (!out) throw InputError("cannot write mesh file '" + path + "'");
  out.precision(9);
  if (ext == ".stl") {
    char header[80] = "stablegrasp binary STL";
    out.write(header, 80);
    const uint32_t count = static_cast<uint32_t>(nf);
    out.write(reinterpret_cast<const char*>(&count), 4);
    for (Eigen::Index f = 0; f < nf; ++f) {
      const Eigen::Vector3d a = mesh.vertices.col(mesh.faces(0, f));
      const Eigen::Vector3d b = mesh.vertices.col(mesh.faces(1, f));
      const Eigen::Vector3d c = mesh.vertices.col(mesh.faces(2, f));
      const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
      float record[12];
      for (int k = 0; k < 3; ++k) {
        record[k] = static_cast<float>(n[k]);
        record[3 + k] = static_cast<float>(s * a[k]);
        record[6 + k] = static_cast<float>(s * b[k]);
        record[9 + k] = static_cast<float>(s * c[k]);
      }
      out.write(reinterpret_cast<const char*>(record), sizeof(record));
      const uint16_t attributes = 0;
      out.write(reinterpret_cast<const char*>(&attributes), 2);
    }
  } else if (ext == ".ply") {
    out << "ply\nformat ascii 1.0\ncomment stablegrasp\nelement vertex " << nv
        << "\nproperty float x\nproperty float y\nproperty float z\nelement face " << nf
        << "\nproperty list uchar int vertex_indices\nend_header\n";
    for (Eigen::Index v = 0; v < nv; ++v)
      out << s * mesh.vertices(0, v) << ' ' << s * mesh.vertices(1, v) << ' '
          << s * mesh.vertices(2, v) << '\n';
    for (Eigen::Index f = 0; f < nf; ++f)
      out << "3 " << mesh.faces(0, f) << ' ' << mesh.faces(1, f) << ' ' << mesh.faces(2, f) << '\n';
  } else if (ext == ".obj") {
    out << "# stablegrasp\n";
    for (Eigen::Index v = 0; v < nv; ++v)
      out << "v " << s * mesh.vertices(0, v) << ' ' << s * mesh.vertices(1, v) << ' '
          << s * mesh.vertices(2, v) << '\n';
    for (Eigen::Index f = 0; f < nf; ++f)
      out << "f " << mesh.faces(0, f) + 1 << ' ' << mesh.faces(1, f) + 1 << ' '
          << mesh.faces(2, f) + 1 << '\n';
  } else if (ext == ".off") {
    out << "OFF\n" << nv << ' ' << nf << " 0\n";
    for (Eigen::Index v = 0; v < nv; ++v)
      out << s * mesh.vertices(0, v) << ' ' << s * mesh.vertices(1, v) << ' '
          << s * mesh.vertices(2, v) << '\n';
    for (Eigen::Index f = 0; f < nf; ++f)
      out << "3 " << mesh.faces(0, f) << ' ' << mesh.faces(1, f) << ' ' << mesh.faces(2, f) << '\n';
  } else {
    throw InputError("unknown mesh extension '" + ext + "' for '" + path +
                     "': use .stl, .ply, .obj or .off");
  }
  out.close();
  if (!out || std::rename(partial.c_str(), path.c_str()) != 0) {
    std::remove(partial.c_str());
    throw InputError("failed while writing mesh file '" + path + "'");
  }
}

}  // namespace stablegrasp::datasets
