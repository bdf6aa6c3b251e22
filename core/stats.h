#pragma once
/// @file Small statistics helpers for reports.

#include <algorithm>
#include <cmath>
#include <vector>

namespace stablegrasp::core {

/// The upper median (element n/2 in sorted order); NaN for no values.
inline double Median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

}  // namespace stablegrasp::core
