#pragma once
/// @file Label images (segments, clusters) as 16-bit PNGs: 0 = none, k = the k-th label.

#include <cstdint>
#include <string>

#include "core/image.h"

namespace stablegrasp::datasets {

/// A label image as a 16-bit PNG (0 = none), written beside and renamed.
/// @throws core::InputError if it cannot be written or a label exceeds 65535.
void WriteLabelPng(const std::string& path, const core::Image<int32_t>& labels);
/// @throws core::InputError for a missing or unreadable (or not 8/16-bit single-channel) PNG.
core::Image<int32_t> ReadLabelPng(const std::string& path);

}  // namespace stablegrasp::datasets
