#pragma once
/// @file Bounds on what the readers of outside input accept, so that a hostile or damaged file
/// gives a clear error instead of a machine that swaps or hangs: the largest mesh (triangles and
/// file size) and the largest image (pixels, from the PNG header before decoding). Process-wide
/// (the CLI sets them once, before any work, from --max-triangles and --max-image-pixels).

#include <cstdint>
#include <optional>
#include <string>
#include <utility>

namespace stablegrasp::datasets {

struct ReadLimits {
  int64_t max_triangles{5'000'000};       ///< Of one mesh, after import.
  int64_t max_mesh_bytes{1LL << 30};      ///< File size of one mesh (1 GiB).
  int64_t max_image_pixels{50'000'000};   ///< Width x height of one depth or grey image.
};
/// The limits in force (defaults until SetReadLimits).
ReadLimits GetReadLimits();
/// @throws core::InputError for a limit < 1.
void SetReadLimits(const ReadLimits& limits);

/// Width and height from a PNG file's IHDR chunk (nothing when it is not a PNG, or too short).
std::optional<std::pair<int64_t, int64_t>> PngSize(const std::string& path);
/// @throws core::InputError when the PNG at `path` says it is larger than max_image_pixels (or
/// has a zero side); other files pass (OpenCV's own limit applies to them).
void CheckImageSize(const std::string& path);

}  // namespace stablegrasp::datasets
