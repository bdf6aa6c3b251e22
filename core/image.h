#pragma once
/// @file A plain row-major image, so that no OpenCV type crosses a module border.

#include <cstddef>
#include <cstdint>
#include <vector>

namespace stablegrasp::core {

template <typename T>
struct Image {
  int width{0};
  int height{0};
  std::vector<T> data;  ///< Row-major, width * height.

  Image() = default;
  Image(int w, int h, T fill = T{}) : width(w), height(h), data(static_cast<size_t>(w) * h, fill) {}
  T& at(int x, int y) { return data[static_cast<size_t>(y) * width + x]; }
  const T& at(int x, int y) const { return data[static_cast<size_t>(y) * width + x]; }
  bool empty() const { return data.empty(); }
};

using DepthImage = Image<float>;  ///< Metres along the optical axis (z), 0 = no return.
using GrayImage = Image<uint8_t>;
using LabelImage = Image<int32_t>;  ///< -1 = background.

}  // namespace stablegrasp::core
