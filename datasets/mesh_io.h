#pragma once
/// @file Mesh import (Assimp) and export. Positions are converted to metres at the border.

#include <string>

#include "core/types.h"

namespace stablegrasp::datasets {

/// The length unit a CAD file is written in.
enum class LengthUnit { kMillimetre, kMetre };

/// Parses "mm" or "m". @throws core::InputError otherwise.
LengthUnit ParseLengthUnit(const std::string& text);
/// Metres per file unit (0.001 for mm).
double MetresPerUnit(LengthUnit unit);

/// Loads a triangle mesh from STL (ascii or binary), OBJ, PLY, OFF or any other format Assimp
/// reads; merges all sub-meshes (node transforms applied), welds bit-identical positions (STL
/// stores one copy per triangle), drops faces that became degenerate, and scales to metres.
/// @throws core::InputError for a missing, empty or unreadable file, a file without triangles,
///         or non-finite vertex coordinates.
core::TriangleMesh LoadMesh(const std::string& path, LengthUnit unit = LengthUnit::kMillimetre);

/// Writes `mesh` (metres) in `unit`; the format follows the extension: .stl (binary), .ply (ascii),
/// .obj or .off. @throws core::InputError if the file cannot be written or the extension is
/// unknown.
void SaveMesh(const std::string& path, const core::TriangleMesh& mesh,
              LengthUnit unit = LengthUnit::kMillimetre);

}  // namespace stablegrasp::datasets
