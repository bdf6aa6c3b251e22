#pragma once
// Shared by the libFuzzer targets: a private scratch folder per process, and files written into
// it from the fuzzer's bytes.

#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

namespace stablegrasp::fuzz {

inline const std::filesystem::path& Scratch() {
  static const std::filesystem::path dir = [] {
    const auto d =
        std::filesystem::temp_directory_path() / ("stablegrasp_fuzz_" + std::to_string(getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

inline void WriteFile(const std::filesystem::path& path, const uint8_t* data, size_t size) {
  std::filesystem::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
}

inline void WriteFile(const std::filesystem::path& path, const std::string& text) {
  WriteFile(path, reinterpret_cast<const uint8_t*>(text.data()), text.size());
}

/// tests/fuzz/fuzz_scene's input format, a scene folder as records of [file selector byte]
/// [length, 2 bytes little-endian][bytes]; the selector picks scene_camera.json, scene_gt.json,
/// scene_cell.json, depth/000000.png or gray/000000.png. Written into `scene` (a record whose
/// length runs past the end takes what is left).
inline void UnpackScene(const uint8_t* data, size_t size, const std::filesystem::path& scene) {
  static const char* kFiles[] = {"scene_camera.json", "scene_gt.json", "scene_cell.json",
                                 "depth/000000.png", "gray/000000.png"};
  size_t at = 0;
  while (at + 3 <= size) {
    const size_t len = std::min<size_t>(size - at - 3, data[at + 1] | (data[at + 2] << 8));
    WriteFile(scene / kFiles[data[at] % 5], data + at + 3, len);
    at += 3 + len;
  }
}

}  // namespace stablegrasp::fuzz
