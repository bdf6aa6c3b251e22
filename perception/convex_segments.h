#pragma once
/// @file The convexity-based grouping of surface patches (segmenter "convex", the default): its
/// parameters and the criterion that joins two patches (LCCP's, Stein et al. 2014). Eigen only.

#include <Eigen/Core>
#include <vector>

namespace stablegrasp::perception {

/// Where depth alone cannot tell two touching objects apart (two boxes face to face), a depth-
/// aligned grey image may cut a segment along a strong, long edge (Canny) that continues a depth
/// crease: where its edge pixels part the segment into pieces of min_piece_share of it each (and
/// min_patches patches), and a crease beside the cut runs the edge's way (within
/// max_turn_deg). A print on a box rarely parts it, and where it does it does not continue a
/// crease. Off by default: on the real scans measured (docs/results.md) it found no object that
/// depth missed and cut a few that depth had whole.
struct ImageCutParams {
  bool enabled{false};
  double canny_low{60}, canny_high{160};  ///< Grey levels of the gradient (3 x 3 Sobel, L2).
  double min_piece_share{0.2};
  double max_turn_deg{25};
  int min_continuing_pixels{10};  ///< Crease pixels beside the cut that run its way.
};

/// Patches on the pixel grid joined across convex boundaries and cut at concave ones.
struct ConvexParams {
  /// m, the spacing of the patch seeds, at the median depth of the points above the plane.
  double patch_size{0.01};
  /// Patch assignment: (distance / seed spacing)^2 + normal_weight |n - n_seed|^2.
  double normal_weight{4};
  int iterations{2};  ///< Of the patch assignment (SLIC); 0: square blocks of patch_size.
  double normal_arm{0.006};  ///< m, how far either side of a pixel its normal's differences reach.
  /// Degrees: a concave boundary whose normals differ less than this is joined (sensor noise).
  double concavity_tolerance_deg{15};
  /// LCCP's sanity criterion: two patches lying along their planes' intersection line (where
  /// convexity is undefined) are not joined.
  bool sanity_check{true};
  /// Two patches with one centroid off the other's plane by more than their normals' turn
  /// explains (a step) plus step_tolerance (m) are not joined.
  bool step_check{true};
  double step_tolerance{0.003};
  /// A junction with more than max_crease_share of its border's pixels on the pixels' crease test
  /// (SegmentationParams' crease_*) cuts, unless each patch lies behind the other's plane (a
  /// clear fold outwards). The crease pixels counted are those of a crease running between the
  /// two patches, or all of them where one patch's centre rises in front of the other's plane by
  /// more than ambiguous_elevation_deg (seen from the other's centre): a patch beside a box
  /// standing on it borders the box's front at a corner, and convexity cannot tell.
  double max_crease_share{0.3};
  double ambiguous_elevation_deg{20};
  /// A concave junction (beyond the tolerance) whose border the crease test judged free of a
  /// crease along at least min_smooth_share of it joins: a smoothly curved surface (a bowl's
  /// inside). false: every concave junction cuts (LCCP).
  bool smooth_concave{true};
  double min_smooth_share{0.5};
  /// Segments of fewer patches than this join the neighbour they share most border with.
  int min_patches{3};
  ImageCutParams image_cuts;
};

/// A surface patch: its pixels, centroid and unit normal (cell frame, towards the camera).
struct Patch {
  int pixels{0};
  int crease_pixels{0};  ///< Of its pixels, those on a concave crease (the pixels' test).
  Eigen::Vector3d centroid{Eigen::Vector3d::Zero()};
  Eigen::Vector3d normal{Eigen::Vector3d::UnitZ()};
};

/// The patches of per-pixel labels (0..count-1, -1 none): centroid and plane normal (principal
/// axes of the points; the mean pixel normal under 6 pixels or for a patch drawn out along a
/// line, whose second spread is under a tenth of its first), normals turned along the pixels'.
std::vector<Patch> MeasurePatches(const std::vector<Eigen::Vector3f>& point,
                                  const std::vector<Eigen::Vector3f>& normal,
                                  const std::vector<int>& label, int count);

/// How adjacent patches meet, by LCCP's criteria: kConvex when the boundary is convex
/// ((n_a - n_b) . (c_a - c_b) >= 0) or concave by less than the tolerance; kConcave beyond it;
/// and, when checked first, kStep (a centroid off the other's plane) or kSingular (the sanity
/// criterion: the patches lie along their planes' intersection, where convexity is undefined).
enum class Junction { kConvex, kConcave, kStep, kSingular };
Junction ClassifyJunction(const Patch& a, const Patch& b, const ConvexParams& params = {});

}  // namespace stablegrasp::perception
