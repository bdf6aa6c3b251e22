#pragma once
/// @file The image loop every dataset command shares: one error policy (an image that fails gets
/// an `error` in its JSON and in the summary's failure list; the batch goes on) and per-image
/// outputs written beside and renamed.

#include <exception>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "core/image.h"
#include "datasets/bop.h"

namespace stablegrasp::pipeline {

struct BatchSummary {
  int images{0};
  int failed{0};
  /// Of the failed, those that failed by an internal error (a bug, memory, the disk: anything but
  /// core::InputError), marked "internal_error": true in their JSON.
  int internal_errors{0};
  nlohmann::json failures = nlohmann::json::array();  ///< [{image, error}]
  double seconds{0};
};

/// Puts the error of an image that threw `e` into its JSON: "error" with the reason, and for
/// anything but core::InputError "internal error: ..." and "internal_error": true.
void SetImageError(nlohmann::json& j, const std::exception& e);

/// Calls `process` on every image of `list`, in order, and writes what it returns (ok: true
/// added) to out_dir/scenes/{scene:06d}_{im:06d}.json; an image whose `process` throws
/// core::InputError, or that the list could not give (list.problems), gets {"ok": false,
/// "error": why} there instead; one whose `process` throws anything else {"ok": false, "error":
/// "internal error: ...", "internal_error": true} (the batch goes on). `process` may set
/// "ok": false itself (with an "error", and "internal_error" when it caught one).
/// `progress(done, total)` after each image.
BatchSummary ForEachImage(const datasets::BopImageList& list, const std::string& out_dir,
                          const std::function<nlohmann::json(const datasets::BopImage&)>& process,
                          const std::function<void(int, int)>& progress = {});

/// A label image as a 16-bit PNG (0 = none), written beside and renamed.
/// @throws core::InputError if it cannot be written or a label exceeds 65535.
void WriteLabelPng(const std::string& path, const core::Image<int32_t>& labels);
/// @throws core::InputError for a missing or unreadable (or not 8/16-bit single-channel) PNG.
core::Image<int32_t> ReadLabelPng(const std::string& path);

}  // namespace stablegrasp::pipeline
