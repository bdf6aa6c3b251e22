#include "datasets/limits.h"

#include <atomic>
#include <cstring>
#include <fstream>

#include "core/error.h"

namespace stablegrasp::datasets {

namespace {
std::atomic<int64_t> g_max_triangles{ReadLimits{}.max_triangles};
std::atomic<int64_t> g_max_mesh_bytes{ReadLimits{}.max_mesh_bytes};
std::atomic<int64_t> g_max_image_pixels{ReadLimits{}.max_image_pixels};
}  // namespace

ReadLimits GetReadLimits() {
  return {g_max_triangles.load(), g_max_mesh_bytes.load(), g_max_image_pixels.load()};
}

void SetReadLimits(const ReadLimits& l) {
  core::ThrowInputErrorUnless(l.max_triangles >= 1 && l.max_mesh_bytes >= 1 &&
                                  l.max_image_pixels >= 1,
                              "read limits must be at least 1");
  g_max_triangles = l.max_triangles;
  g_max_mesh_bytes = l.max_mesh_bytes;
  g_max_image_pixels = l.max_image_pixels;
}

std::optional<std::pair<int64_t, int64_t>> PngSize(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  unsigned char h[24];
  if (!f.read(reinterpret_cast<char*>(h), sizeof(h))) return std::nullopt;
  static const unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (std::memcmp(h, kSignature, 8) != 0 || std::memcmp(h + 12, "IHDR", 4) != 0)
    return std::nullopt;
  auto be32 = [&](int at) {
    return static_cast<int64_t>(h[at]) << 24 | static_cast<int64_t>(h[at + 1]) << 16 |
           static_cast<int64_t>(h[at + 2]) << 8 | static_cast<int64_t>(h[at + 3]);
  };
  return std::make_pair(be32(16), be32(20));
}

void CheckImageSize(const std::string& path) {
  const auto size = PngSize(path);
  if (!size) return;
  const auto [w, h] = *size;
  core::ThrowInputErrorUnless(w > 0 && h > 0, "image '" + path + "' says it is " +
                                                  std::to_string(w) + "x" + std::to_string(h));
  const int64_t limit = g_max_image_pixels.load();
  // Each side is below 2^32, so the product is computed without overflow (a signed one was UB:
  // found by tests/fuzz/fuzz_scene).
  const uint64_t pixels = static_cast<uint64_t>(w) * static_cast<uint64_t>(h);
  core::ThrowInputErrorUnless(
      pixels <= static_cast<uint64_t>(limit),
      "image '" + path + "' is " + std::to_string(w) + "x" + std::to_string(h) + " (" +
          std::to_string(pixels / 1000000) + " MP), more than the limit of " +
          std::to_string(limit) + " pixels (--max-image-pixels)");
}

}  // namespace stablegrasp::datasets
