#pragma once
/// @file `stablegrasp report`: one self-contained HTML page (no network: charts as inline SVG,
/// figures embedded as data URIs) of a localize or run results folder, optionally against a
/// baseline folder.

#include <string>

namespace stablegrasp::pipeline {

struct ReportParams {
  std::string results_dir;
  std::string baseline_dir;  ///< Optional: differences to it.
  std::string out;           ///< The HTML file.
  /// Figures embedded at most (worst cases first); a bound on the file's size.
  int max_figures{40};
};

struct ReportSummary {
  int images{0};
  int objects{0};
  int figures{0};  ///< Embedded.
  size_t bytes{0};
};

/// Reads results_dir (summary.json, scenes/*.json, figures/, evaluation.json when `evaluate` ran
/// on it) and writes the page: the summary and per-model tables, per-stage latency histograms,
/// pose-error CDFs, SSM and epsilon histograms, a Table I style row per object, the worst cases
/// first with their figures (the top view of paper Fig. 5 and the scene overlay), and with a
/// baseline the metrics side by side and the objects whose outcome changed. Written beside and
/// renamed.
/// @throws core::InputError for a folder that is not a localize or run output.
ReportSummary WriteReport(const ReportParams& params);

/// RFC 4648 base64 of `bytes` (for data URIs).
std::string Base64(const std::string& bytes);

}  // namespace stablegrasp::pipeline
