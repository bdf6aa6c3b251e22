#pragma once
/// @file Segmentation of a depth image on its pixel grid: the support plane (belt or table), the
/// points above it, segments (objects: surface patches joined across convex boundaries and cut at
/// concave ones and depth edges), and clusters of touching segments, with normals. PCL stays
/// inside the .cc files.

#include <algorithm>
#include <limits>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/image.h"
#include "core/types.h"
#include "geometry/model.h"
#include "perception/convex_segments.h"
#include "perception/point_cloud.h"
#include "perception/sensor_profile.h"
#include "perception/support_relations.h"

namespace stablegrasp::perception {

/// PCL's supervoxels and LCCP, the baseline segmenter ("lccp"): the support plane removed, then
/// pcl::SupervoxelClustering (single-camera transform, colour ignored) and pcl::LCCPSegmentation
/// (smoothness check on, no k-convexity).
struct LccpParams {
  double voxel_size{0.0075};  ///< m.
  double seed_size{0.03};     ///< m.
  double normal_importance{4};  ///< Against spatial importance 1.
  double concavity_tolerance_deg{15};
  bool sanity_check{true};
  int min_supervoxels{3};  ///< Segments of fewer supervoxels join their largest neighbour.
};

struct SegmentationParams {
  /// What cuts the points above the plane into segments: "convex" (surface patches joined across
  /// convex boundaries and cut at concave ones: ConvexParams), "lccp" (PCL's supervoxels and
  /// LCCP: LccpParams, the baseline), "crease" (surfaces cut at depth edges and at concave creases
  /// found pixel by pixel: the crease_* parameters).
  std::string method{"convex"};
  ConvexParams convex;
  LccpParams lccp;
  SupportParams support;  ///< Which segment rests on which.
  /// Where no support plane is found (a bin, a wall), segment every valid point all the same:
  /// belt_found stays false and the reason says so; no segment has a support.
  bool without_support{true};

  // The support plane.
  double plane_distance{0.004};   ///< m, RANSAC inlier distance to the plane.
  double max_plane_tilt_deg{10};  ///< The plane's normal may deviate this much from the cell's z.
  int ransac_iterations{300};
  int plane_sample_points{4000};  ///< RANSAC runs on an even subsample of about this many points.
  /// m, keep points at least this far above the plane (3 sigma of the noise at 1 m), and at
  /// least min_height_sigmas x the sensor's sigma at the point's depth (farther than about 1 m) ...
  double min_height{0.006};
  double min_height_sigmas{3};
  double max_height{0.35};  ///< ... and at most this far (the largest products are 0.3 m).
  /// m, when finite: keep |y| below this (inside a belt's rails) and |x| below the length (the
  /// cell configuration's belt); infinite for a table.
  double belt_half_width{std::numeric_limits<double>::infinity()};
  double belt_half_length{std::numeric_limits<double>::infinity()};
  /// m, when finite: a dominant plane farther than this from the cell's z = 0 (where a calibrated
  /// cell's belt is) is not the belt (seen from far enough, a floor below it fills more of the
  /// image), and the plane is fitted again to the points this close to z = 0.
  double max_plane_offset{std::numeric_limits<double>::infinity()};
  /// Keeps the points inside a belt of this width and length (m) centred on the cell's origin,
  /// 5 mm clear of its rails, and fits the plane within 50 mm of the belt's calibrated height.
  void LimitToBelt(double width, double length) {
    belt_half_width = width / 2 - 0.005, belt_half_length = length / 2;
    max_plane_offset = 0.05;
  }
  /// Also keeps only the points inside a bin's walls (inside width along x, depth along y, m,
  /// centred on the cell's origin), `wall_clearance` clear of them: the walls are the cell's,
  /// not products.
  void LimitToBin(double width, double depth, double wall_clearance = 0.005) {
    belt_half_length = std::min(belt_half_length, width / 2 - wall_clearance);
    belt_half_width = std::min(belt_half_width, depth / 2 - wall_clearance);
  }
  /// Keep only points above the plane's own region, the convex hull (top view) of its connected
  /// patches of pixels at least region_min_share of the largest (objects part a table's pixels)
  /// grown by `region_margin` (m): each connected piece of points above the plane with a point in
  /// it (an object overhanging the table's edge is kept whole).
  bool bound_by_plane_region{true};
  double region_min_share{0.05};
  double region_margin{0.01};

  // Surfaces on the pixel grid.
  SensorProfile sensor;  ///< The noise the thresholds allow for.
  /// Neighbouring pixels are one surface unless their depths differ by more than a surface this
  /// steep (seen from the camera) and 4 sigma of the noise: a depth edge (or flying pixels).
  double max_surface_slope_deg{78};
  /// Surfaces across a gap of up to this many pixels without depth (dropouts) are one cluster
  /// when their depths are continuous.
  int max_gap_px{3};
  /// Concave creases (where a stacked box meets the one below, or two touching products) cut the
  /// surfaces: a pixel is on a crease when its depth lies behind the chord between two points
  /// `crease_arm` (m) away on either side (in inverse depth, linear on a plane) by more than
  /// crease_ratio x the arm plus the test's own noise: measured on the support plane (99th
  /// percentile, scaled to each depth by the sensor's sigma), else 2 quantisation steps and 1.2
  /// sigma of the sensor profile.
  double crease_arm{0.012};
  double crease_ratio{0.12};
  int crease_dilation{2};  ///< Pixels a crease is grown by (closing gaps in its line).
  bool cut_creases{true};  ///< false: surfaces only end at depth edges (clusters = segments).
  /// m^2: a surface smaller than this joins the neighbour it shares most border with, or is
  /// dropped (flying pixels, noise); a cluster smaller than this is dropped and counted.
  double min_segment_area{4e-5};
  /// A cluster needs at least this many points (registration works on points).
  int min_cluster_points{30};
  double normal_radius{0.005};  ///< m, radius of the normals' neighbourhood.
  /// Clusters with normals (EstimateNormals over all points above the plane). Registration
  /// computes a cluster's normals itself when it needs them (the feature fallback), so the
  /// default leaves them out: on a 1000 px focal camera they cost half a second per image.
  bool compute_normals{false};
};

/// The sizes of the parts a scan may show (a model library's): they bound the thresholds that
/// are lengths, tuned to 20-300 mm parts, from above (ForParts).
struct PartSizes {
  double thinnest{0};       ///< m, the lowest top over every part's resting poses.
  double narrowest{0};      ///< m, the smallest top-view extent over every part's resting poses.
  double smallest_face{0};  ///< m^2, the smallest face of any part's bounding box.
  double largest{0};        ///< m, the largest bounding-box diagonal.
};

/// `base` with its lengths fitted to the parts: min_height at most half the thinnest rest (a part
/// lying flat keeps its top), crease_arm and the convex patches' size at most half the narrowest
/// view (an arm reaching across a small part standing between taller ones would make all of it a
/// crease), min_segment_area at most a quarter of the smallest face, and max_height at least 1.2 x
/// the largest part. Parts of 20 mm and more leave the defaults as they are. Sizes <= 0 are
/// ignored.
SegmentationParams ForParts(const PartSizes& parts, SegmentationParams base = {});

/// `base` limited to the points inside a cell configuration's belt (LimitToBelt).
inline SegmentationParams ForBelt(const geometry::Belt& belt, SegmentationParams base = {}) {
  base.LimitToBelt(belt.width, belt.length);
  return base;
}

/// One segment found on the image: an object, or a part of one ("crease": a surface).
struct Segment {
  int cluster{-1};  ///< The cluster (index into Segmentation::clusters) it belongs to.
  bool image_cut{false};  ///< Cut off its neighbour along an edge of the grey image.
  SegmentSupport support;  ///< What it rests on (segment indices), its layer in a pile.
  int pixels{0};
  double area{0};  ///< m^2, of the surface seen (pixel footprints at their depth).
  Eigen::Vector3d centroid_C{Eigen::Vector3d::Zero()};
  double height{0};  ///< m, the highest point above the plane (98th percentile).
};

struct Segmentation {
  std::string method;  ///< The segmenter (SegmentationParams::method).
  bool belt_found{false};
  std::string reason;                 ///< Why nothing could be segmented, empty on success.
  Eigen::Vector4d plane{0, 0, 1, 0};  ///< Support plane in the cell: n . p + d = 0, n up.
  int plane_inliers{0};               ///< Valid pixels within plane_distance of it.
  double plane_rms{0};  ///< m, RMS distance of the plane's own patch to it (the sensor's noise).
  /// Cell frame (normals towards the camera when compute_normals), each a connected group of
  /// surfaces (touching products stay together), largest first.
  std::vector<Cloud> clusters;
  std::vector<Segment> segments;  ///< Ordered by cluster, then largest first.
  /// Per pixel: 0 = none, k >= 1 = segments[k - 1].
  core::Image<int32_t> segment_labels;
  int small_clusters_dropped{0};  ///< Clusters under min_segment_area or min_cluster_points.
  /// m, the crease test's noise measured on the plane at its median depth (-1: too little plane
  /// in view, the sensor profile's allowance used).
  double crease_noise{-1};
};

/// Unit normals of `points` (PCL's radius search, `radius` m), turned towards `viewpoint`; where a
/// point has too few neighbours, the direction to the viewpoint.
core::Points3 EstimateNormals(const core::Points3& points, const Eigen::Vector3d& viewpoint,
                              double radius = 0.005);

/// Makes clusters a and b (a != b) one: clusters[a] becomes both clouds, b's surfaces join a, and
/// b is removed (the clusters after it move down by one). Clusters and surfaces keep their order
/// otherwise (the merged cluster is no longer sorted by size). Returns the union's index: a, or
/// a - 1 when b came before it. @throws std::out_of_range on an index outside the clusters.
int MergeClusters(Segmentation& segmentation, int a, int b);

/// The cluster labels of a segmentation: 0 = none, k >= 1 = clusters[k - 1].
core::Image<int32_t> ClusterLabels(const Segmentation& segmentation);

/// Segments a depth image (m) seen by `camera` at X_CK in the cell: the support plane (RANSAC,
/// within max_plane_tilt of the cell's z), the points above it and inside its region, segments
/// (params.method) and clusters of segments that touch. Expected failures (no valid pixel, no
/// plane) are values with a reason.
/// @throws core::InputError when the image and the intrinsics differ in size, or for an unknown
/// method.
/// With `gray` (depth-aligned, the same size), the convex segmenter may cut along its edges.
Segmentation SegmentScene(const core::DepthImage& depth, const core::CameraIntrinsics& camera,
                          const core::Pose& X_CK, const SegmentationParams& params = {},
                          const core::GrayImage* gray = nullptr);

/// A cell frame measured from the depth alone: the dominant plane facing the camera (its normal
/// within max_tilt_deg of the optical axis) becomes z = 0 with z towards the camera, x along the
/// camera's x projected on it, the origin below the image centre.
struct PlaneFrame {
  bool found{false};
  std::string reason;
  core::Pose X_CK{core::Pose::Identity()};
  int inliers{0};
};
PlaneFrame EstimatePlaneFrame(const core::DepthImage& depth, const core::CameraIntrinsics& camera,
                              double plane_distance = 0.004, double max_tilt_deg = 75,
                              int ransac_iterations = 300);

}  // namespace stablegrasp::perception
