#pragma once
/// @file Our readers of PLY and OFF meshes (datasets/mesh_io.cc routes those files here; Assimp
/// reads the other formats). Assimp 5.2's readers of these two formats allocate what a file's
/// counts declare before reading the data (a 600-byte PLY or OFF asked for 1.6 to 17 GB, found by
/// tests/fuzz/fuzz_mesh), so these grow their arrays as the data is read, and never more than the
/// file holds. tests/datasets/polygon_files_test.cc checks them against Assimp's on whole files.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace stablegrasp::datasets {

/// A mesh as a file stores it: positions in the file's unit, polygons as vertex indices (not yet
/// checked against the vertex count; a polygon may have fewer than 3).
struct PolygonSoup {
  std::vector<std::array<float, 3>> positions;
  std::vector<uint32_t> corners;     ///< The polygons' vertex indices, one after the other.
  std::vector<size_t> polygon_ends;  ///< Polygon i is corners[ends[i-1] .. ends[i]).
};

/// True when `head` (the file's first bytes) begins with "ply" in any case, as Assimp's PLY
/// reader accepts it, or `extension` (lower case, with the dot) is ".ply".
bool LooksLikePly(const std::string& head, const std::string& extension);
/// True when `head` begins with "off" in any case (Assimp's OFF signature) or `extension` is
/// ".off".
bool LooksLikeOff(const std::string& head, const std::string& extension);

/// Reads an ascii or binary (little- or big-endian) PLY: the element "vertex" (scalar x, y, z of
/// any type) and the element "face" (a list vertex_indices or vertex_index); other elements and
/// properties are read past. @throws core::InputError naming `path` and what is wrong.
PolygonSoup ReadPly(const std::string& path, const std::string& bytes);

/// Reads an ascii OFF ([ST][C][N][4][n]OFF, or no keyword): one vertex a line (the first three
/// numbers, divided by the fourth for 4OFF), one polygon a line (its count, then the indices).
/// @throws core::InputError naming `path` and what is wrong (binary OFF is not supported).
PolygonSoup ReadOff(const std::string& path, const std::string& bytes);

}  // namespace stablegrasp::datasets
