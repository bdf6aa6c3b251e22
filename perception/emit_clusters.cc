// Per-pixel segment and cluster ids to the Segmentation's clusters (clouds) and segments.

#include <algorithm>
#include <map>

#include "perception/segmenters.h"

namespace stablegrasp::perception::detail {
namespace {

/// The pixels of every cluster kept (area and points enough), largest first (ties by id).
std::vector<std::vector<int>> KeptClusters(const DepthGrid& g, const PixelGroups& groups,
                                           const SegmentationParams& p, int* dropped) {
  std::map<int, std::vector<int>> by_id;
  for (size_t i = 0; i < g.size(); ++i)
    if (groups.segment[i] >= 0) by_id[groups.cluster[i]].push_back(static_cast<int>(i));
  std::vector<std::vector<int>> kept;
  for (auto& [id, px] : by_id) {
    double a = 0;
    for (int i : px) a += PixelArea(g.z[static_cast<size_t>(i)], g.focal);
    if (a < p.min_segment_area || static_cast<int>(px.size()) < p.min_cluster_points) {
      ++*dropped;
      continue;
    }
    kept.push_back(std::move(px));
  }
  std::stable_sort(kept.begin(), kept.end(),
                   [](const auto& a, const auto& b) { return a.size() > b.size(); });
  return kept;
}

/// Normals of every point above the plane (PCL's radius search, turned towards the camera).
std::vector<Eigen::Vector3d> NormalsAbove(const DepthGrid& g, const Support& support,
                                          const SegmentationParams& p, const core::Pose& X_CK) {
  std::vector<Eigen::Vector3d> normal_of(g.size(), Eigen::Vector3d::Zero());
  std::vector<size_t> above;
  for (size_t i = 0; i < g.size(); ++i)
    if (support.above[i]) above.push_back(i);
  core::Points3 pts(3, static_cast<Eigen::Index>(above.size()));
  for (size_t k = 0; k < above.size(); ++k) pts.col(static_cast<Eigen::Index>(k)) = g.P[above[k]];
  const core::Points3 normals = EstimateNormals(pts, X_CK.translation(), p.normal_radius);
  for (size_t k = 0; k < above.size(); ++k)
    normal_of[above[k]] = normals.col(static_cast<Eigen::Index>(k));
  return normal_of;
}

/// The segment of pixels `idx` (into the cluster's `px`), labelled `label` in the image.
Segment MakeSegment(const DepthGrid& g, const Support& support, const std::vector<int>& px,
                    const std::vector<int>& idx, int cluster, int32_t label,
                    core::Image<int32_t>& labels) {
  Segment s;
  s.cluster = cluster;
  s.pixels = static_cast<int>(idx.size());
  std::vector<float> heights;
  for (int j : idx) {
    const size_t i = static_cast<size_t>(px[static_cast<size_t>(j)]);
    s.area += PixelArea(g.z[i], g.focal);
    s.centroid_C += g.P[i];
    heights.push_back(support.height[i]);
    labels.data[i] = label;
  }
  s.centroid_C /= static_cast<double>(idx.size());
  const size_t q = std::min(heights.size() - 1, heights.size() * 98 / 100);
  std::nth_element(heights.begin(), heights.begin() + static_cast<std::ptrdiff_t>(q),
                   heights.end());
  s.height = heights[q];
  return s;
}

}  // namespace

void EmitClusters(const DepthGrid& g, const Support& support, const PixelGroups& groups,
                  const SegmentationParams& p, const core::Pose& X_CK, Segmentation& out) {
  const std::vector<std::vector<int>> kept =
      KeptClusters(g, groups, p, &out.small_clusters_dropped);
  if (kept.empty()) {
    out.reason = "nothing on the belt";
    return;
  }
  std::vector<Eigen::Vector3d> normal_of;
  if (p.compute_normals) normal_of = NormalsAbove(g, support, p, X_CK);
  for (size_t c = 0; c < kept.size(); ++c) {
    Cloud cloud;
    const auto& px = kept[c];
    cloud.pixels = px;
    cloud.points.resize(3, static_cast<Eigen::Index>(px.size()));
    if (p.compute_normals) cloud.normals.resize(3, static_cast<Eigen::Index>(px.size()));
    std::map<int, std::vector<int>> surfaces;  // segment id -> indices into px
    for (size_t j = 0; j < px.size(); ++j) {
      const size_t i = static_cast<size_t>(px[j]);
      const auto col = static_cast<Eigen::Index>(j);
      cloud.points.col(col) = g.P[i];
      if (p.compute_normals) cloud.normals.col(col) = normal_of[i];
      surfaces[groups.segment[i]].push_back(static_cast<int>(j));
    }
    std::vector<std::pair<int, std::vector<int>>> parts(surfaces.begin(), surfaces.end());
    std::stable_sort(parts.begin(), parts.end(), [](const auto& a, const auto& b) {
      return a.second.size() > b.second.size();
    });
    for (const auto& [id, idx] : parts) {
      const auto label = static_cast<int32_t>(out.segments.size() + 1);
      out.segments.push_back(MakeSegment(g, support, px, idx, static_cast<int>(c), label,
                                         out.segment_labels));
      out.segments.back().image_cut =
          !groups.image_cut.empty() && groups.image_cut[static_cast<size_t>(id)] != 0;
    }
    out.clusters.push_back(std::move(cloud));
  }
}

}  // namespace stablegrasp::perception::detail
