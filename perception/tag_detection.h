#pragma once
/// @file AprilTag detection on grey images (the AprilTag library, confined to tag_detection.cc).

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "core/image.h"
#include "core/types.h"

namespace stablegrasp::perception {

struct TagDetectorParams {
  std::string family{"tag36h11"};
  /// quad_decimate: > 1 is faster; 0 = automatic (2 from 1000 px wide, else 1): the fastest at
  /// equal accuracy on generated 640x480 and 1280x720 scans (docs/results.md).
  double decimate{0};
  /// quad_sigma: Gaussian blur before quad detection (px); < 0 = automatic (0.8 when decimating,
  /// which suppresses sensor-noise quads, else 0).
  double blur{-1};
  int threads{1};
  bool refine_edges{true};
  int max_hamming{1};                ///< Reject detections with more corrected bits.
  double min_decision_margin{20.0};  ///< Reject weaker detections (AprilTag's decision margin).
};

struct TagDetection {
  int id{0};
  /// Corners in OpenCV pixel convention (pixel centres at integers; the library's +0.5 offset is
  /// removed), in AprilTag order (see datasets::TagCorners_T); as seen, i.e. still distorted.
  std::array<Eigen::Vector2d, 4> corners;
  int hamming{0};
  double decision_margin{0};
};

struct TagDetections {
  std::vector<TagDetection> tags;  ///< Accepted, sorted by id.
  int rejected{0};                 ///< Dropped by max_hamming / min_decision_margin.
};

/// Reusable detector (family tables are built once).
class TagDetector {
 public:
  /// @throws core::InputError for an unknown family or invalid parameters.
  explicit TagDetector(const TagDetectorParams& params = {});
  ~TagDetector();
  TagDetector(const TagDetector&) = delete;
  TagDetector& operator=(const TagDetector&) = delete;
  /// @throws core::InputError for an empty image.
  TagDetections Detect(const core::GrayImage& image) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace stablegrasp::perception
