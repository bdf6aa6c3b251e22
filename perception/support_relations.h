#pragma once
/// @file Which segment rests on which, and which on the support plane: a pile is picked from the
/// top, and a segment resting on another object is not lying on the belt. Eigen only.

#include <vector>

#include "core/image.h"
#include "core/types.h"

namespace stablegrasp::perception {

struct SupportParams {
  /// m: a segment whose lowest points (2nd percentile) come this close to the plane rests on it
  /// (at least 3 x the plane's measured noise).
  double plane_contact{0.015};
  /// Degrees: a surface supports what rests on it where its normal is this close to up.
  double max_support_tilt_deg{45};
  /// m: a contact is where segment a meets segment b on b's up-facing surface with a's points
  /// rising above it by at least this (a's median height), and at a's bottom: a's lowest points
  /// (2nd percentile) at most bottom_tolerance below it (a box standing beside a lower one, its
  /// side against the other's top, does not rest on it).
  double min_rise{0.01};
  double bottom_tolerance{0.01};
  /// A segment rests on another when at least this many border pixels are contacts, and at least
  /// min_contact_share of the border between them.
  int min_contact_pixels{6};
  double min_contact_share{0.2};
};

/// The support of one segment.
struct SegmentSupport {
  bool on_plane{false};  ///< Its lowest points reach the support plane.
  std::vector<int> rests_on;  ///< Segments (indices) it rests on, most contact first.
  /// 0: nothing under it but the plane (or nothing seen); else 1 + the highest layer it rests on.
  int layer{0};
  bool top{true};  ///< Nothing rests on it: a pile is picked from these first.
};

/// The support relations of the segments of `labels` (0: none, k >= 1: segment k - 1; `count`
/// segments) from the pixels' cell-frame points `P` and heights above the plane (one per pixel,
/// row-major), the plane's normal `up` and its measured noise `plane_rms` (m). A pair resting on
/// each other keeps the direction with more contact; the layers break any cycle left.
std::vector<SegmentSupport> SupportRelations(const core::Image<int32_t>& labels, int count,
                                             const std::vector<Eigen::Vector3d>& P,
                                             const std::vector<float>& height,
                                             const Eigen::Vector3d& up, double plane_rms,
                                             const SupportParams& params = {});

}  // namespace stablegrasp::perception
