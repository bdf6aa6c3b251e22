#pragma once
/// @file The shape of the paper's Table I: initial random vs final SSM for 3, 4 and 5 fingers.

#include <cstdint>
#include <string>
#include <vector>

namespace stablegrasp::pipeline {

struct PaperTableRow {
  std::string product;
  int fingers{0};
  int nodes{0};
  double initial_ssm{0};  ///< m
  double final_ssm{0};    ///< m
  double epsilon{0};
  bool force_closure{false};
  double time_ms{0};
};

/// Plans on the built-in closure and two irregular products with the GA (default parameters,
/// resampled nodes at `spacing` metres) for 3, 4 and 5 fingers.
std::vector<PaperTableRow> MakePaperTable(uint64_t seed = 1, double spacing = 0.0015);

/// The table as aligned text (SSM in mm).
std::string FormatPaperTable(const std::vector<PaperTableRow>& rows);

}  // namespace stablegrasp::pipeline
