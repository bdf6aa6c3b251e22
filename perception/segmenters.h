#pragma once
/// @file Internal to perception: the segmenters SegmentScene chooses from (SegmentationParams::
/// method), each from the points above the support plane to per-pixel segment and cluster ids,
/// and the step that turns those ids into the Segmentation's clusters and segments.

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>
#include <vector>

#include "perception/depth_grid.h"
#include "perception/segmentation.h"

namespace stablegrasp::perception::detail {

/// Per pixel: the segment (-1: none) and the connected group of segments (cluster) it is in.
/// Ids are any non-negative integers; EmitClusters orders and renumbers them.
struct PixelGroups {
  std::vector<int> segment;
  std::vector<int> cluster;
  std::vector<uint8_t> image_cut;  ///< Per segment id, when an image edge cut it off (or empty).
};

/// The concave crease pixels among those above the plane (SegmentationParams' crease_*), grown
/// by crease_dilation pixels so that a crease line with a gap still cuts. The test's noise
/// measured on the plane goes to *noise (-1: too little plane, the sensor profile's used); with
/// `tested`, which pixels the test could judge (a chord on one surface in some direction); with
/// `line`, the chord across each crease pixel (before growing; kNoCrease elsewhere): 0 along x,
/// 1 along y, 2 along x = y, 3 along x = -y (the crease runs across it). `smoothed` is
/// SmoothedDepth(grid, continuous).
constexpr uint8_t kNoCrease = 255;
std::vector<uint8_t> CreaseMask(const DepthGrid& grid, const Continuity& continuous,
                                const std::vector<float>& smoothed, const Support& support,
                                const SegmentationParams& params, double* noise,
                                std::vector<uint8_t>* tested, std::vector<uint8_t>* line = nullptr);

/// Surfaces cut at depth edges and at concave creases found pixel by pixel ("crease"); also sets
/// out.crease_noise.
PixelGroups CreaseSurfaces(const DepthGrid& grid, const Continuity& continuous,
                           const Support& support, const SegmentationParams& params,
                           Segmentation& out);

/// The clusters and segments of `groups` in `out`: a cluster under min_segment_area or
/// min_cluster_points is dropped (and counted), the rest are ordered largest first (ties by id),
/// each cluster's segments largest first; out.segment_labels numbers the segments from 1. With
/// params.compute_normals, the clusters get normals (EstimateNormals over every point above the
/// plane). out.reason says "nothing on the belt" when no cluster is kept.
void EmitClusters(const DepthGrid& grid, const Support& support, const PixelGroups& groups,
                  const SegmentationParams& params, const core::Pose& X_CK, Segmentation& out);

/// m^2 a pixel of depth z sees at focal length f (px).
inline double PixelArea(double z, double f) { return std::pow(z / f, 2); }

/// Border counts between labels a < b.
using Borders = std::map<std::pair<int, int>, int>;

/// Counts borders between labels 0..labels-1 in adjacency lists (a label has few neighbours),
/// then hands them over as Borders.
class BorderCounter {
 public:
  explicit BorderCounter(int labels) : lists_(static_cast<size_t>(labels)) {}
  void Add(int l, int m, int n = 1) {
    auto& list = lists_[static_cast<size_t>(std::min(l, m))];
    const int b = std::max(l, m);
    for (auto& [k, count] : list)
      if (k == b) {
        count += n;
        return;
      }
    list.push_back({b, n});
  }
  Borders Finish() {
    Borders out;
    for (size_t a = 0; a < lists_.size(); ++a) {
      std::sort(lists_[a].begin(), lists_[a].end());
      for (const auto& [b, n] : lists_[a]) out.emplace_hint(out.end(), std::pair{static_cast<int>(a), b}, n);
    }
    return out;
  }

 private:
  std::vector<std::vector<std::pair<int, int>>> lists_;
};

/// Calls visit(l, m, i, j) for each continuous border of pixel i = (x, y), label l >= 0, with its
/// right, lower and two lower diagonal neighbours j whose label m >= 0 differs.
template <typename Visit>
void ForEachBorder(const DepthGrid& g, const Continuity& continuous, int x, int y,
                   const std::vector<int>& label, Visit&& visit) {
  const int W = g.width;
  const size_t i = g.Index(x, y);
  const int l = label[i];
  for (const size_t j : {i + 1, i + static_cast<size_t>(W)}) {
    if ((j == i + 1 && x + 1 >= W) || j >= g.size()) continue;
    const int m = label[j];
    if (m >= 0 && m != l && continuous(i, j, 1)) visit(l, m, i, j);
  }
  // Diagonal neighbours border too (a speck at an edge touches its product by a corner).
  if (y + 1 < g.height)
    for (const int dx : {-1, 1}) {
      if (x + dx < 0 || x + dx >= W) continue;
      const size_t j = i + static_cast<size_t>(W) + static_cast<size_t>(dx);
      const int m = label[j];
      if (m >= 0 && m != l && continuous(i, j, std::sqrt(2.0))) visit(l, m, i, j);
    }
}

/// Counts, in `border`, the borders ForEachBorder visits.
void AddPixelBorders(const DepthGrid& grid, const Continuity& continuous, int x, int y,
                     const std::vector<int>& label, BorderCounter& border);
/// Counts the borders of pixel (x, y) across a gap of up to max_gap_px pixels without depth to
/// the right and below (dropouts at grazing angles and edges), where the depths either side are
/// continuous: such surfaces are one cluster.
void AddGapBorders(const DepthGrid& grid, const Continuity& continuous, int max_gap_px, int x,
                   int y, const std::vector<int>& label, BorderCounter& border);

/// Groups under `min_area` (any measure: m^2, patches) join the neighbour they share most border
/// with (smallest first); a group whose whole union stays small with no neighbour left is marked
/// in `dropped` (per root). `groups` starts as singletons.
void MergeSmallGroups(const std::vector<double>& area, const Borders& border, double min_area,
                      UnionFind& groups, std::vector<uint8_t>& dropped);

/// Patches joined across convex boundaries (ConvexParams in params.convex); with a grey image of
/// the depth's size, cut along its edges where they continue a crease (ImageCutParams).
/// `crease_noise` (optional) receives the crease test's noise measured on the plane.
PixelGroups ConvexSegments(const DepthGrid& grid, const Continuity& continuous,
                           const Support& support, const SegmentationParams& params,
                           const core::Pose& X_CK, const core::GrayImage* gray,
                           double* crease_noise = nullptr);

/// The grey image's Canny edges (1: edge) and each edge pixel's line direction (rad, [0, pi):
/// across its gradient); empty when cuts are off or the image is absent or of another size than
/// width x height.
struct EdgeMap {
  std::vector<uint8_t> edge;
  std::vector<float> angle;
};
EdgeMap ImageEdges(const core::GrayImage* gray, int width, int height, const ImageCutParams& params);

/// Cuts each segment of `groups` along the image edges where they part it into pieces of
/// min_piece_pixels (and min_piece_share of it) each, and the cut continues a crease (a crease
/// pixel of `crease_line` within two pixels of the edge runs the edge's way); the pieces become
/// segments (the edge's pixels go to the piece reached first), marked in groups.image_cut.
void CutAlongImageEdges(const DepthGrid& grid, const Continuity& continuous, const EdgeMap& edges,
                        const std::vector<uint8_t>& crease_line, const ImageCutParams& params,
                        int min_piece_pixels, PixelGroups& groups);

/// PCL's supervoxels and LCCP (LccpParams in params.lccp), the baseline.
PixelGroups LccpSegments(const DepthGrid& grid, const Support& support,
                         const SegmentationParams& params);

}  // namespace stablegrasp::perception::detail
