#include "perception/segmentation.h"

#include <pcl/features/normal_3d.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>

#include <algorithm>
#include <stdexcept>
#include <string>

#include "core/error.h"
#include "perception/depth_grid.h"
#include "perception/segmenters.h"

namespace stablegrasp::perception {

int MergeClusters(Segmentation& s, int a, int b) {
  const int n = static_cast<int>(s.clusters.size());
  if (a < 0 || b < 0 || a >= n || b >= n || a == b)
    throw std::out_of_range("MergeClusters: clusters " + std::to_string(a) + " and " +
                            std::to_string(b) + " of " + std::to_string(n));
  s.clusters[static_cast<size_t>(a)] =
      Concatenate(s.clusters[static_cast<size_t>(a)], s.clusters[static_cast<size_t>(b)]);
  s.clusters.erase(s.clusters.begin() + b);
  for (Segment& seg : s.segments) {
    if (seg.cluster == b) seg.cluster = a;
    if (seg.cluster > b) --seg.cluster;
  }
  return a < b ? a : a - 1;
}

core::Image<int32_t> ClusterLabels(const Segmentation& s) {
  core::Image<int32_t> out(s.segment_labels.width, s.segment_labels.height, 0);
  for (size_t i = 0; i < out.data.size(); ++i) {
    const int l = s.segment_labels.data[i];
    if (l > 0) out.data[i] = s.segments[static_cast<size_t>(l - 1)].cluster + 1;
  }
  return out;
}

core::Points3 EstimateNormals(const core::Points3& points, const Eigen::Vector3d& viewpoint,
                              double radius) {
  core::Points3 out(3, points.cols());
  if (points.cols() == 0) return out;
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  cloud->reserve(static_cast<size_t>(points.cols()));
  for (Eigen::Index i = 0; i < points.cols(); ++i)
    cloud->push_back(pcl::PointXYZ(static_cast<float>(points(0, i)),
                                   static_cast<float>(points(1, i)),
                                   static_cast<float>(points(2, i))));
  auto tree = std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>();
  tree->setInputCloud(cloud);
  pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
  ne.setInputCloud(cloud);
  ne.setSearchMethod(tree);
  ne.setRadiusSearch(radius);
  ne.setViewPoint(static_cast<float>(viewpoint.x()), static_cast<float>(viewpoint.y()),
                  static_cast<float>(viewpoint.z()));
  pcl::PointCloud<pcl::Normal> normals;
  ne.compute(normals);
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    const auto& n = normals[static_cast<size_t>(i)];
    const Eigen::Vector3d v(n.normal_x, n.normal_y, n.normal_z);
    out.col(i) = v.allFinite() && v.norm() > 0.5
                     ? v.normalized()
                     : Eigen::Vector3d((viewpoint - points.col(i)).normalized());  // too few
  }
  return out;
}

SegmentationParams ForParts(const PartSizes& parts, SegmentationParams p) {
  if (parts.thinnest > 0) p.min_height = std::min(p.min_height, 0.5 * parts.thinnest);
  if (parts.narrowest > 0) p.crease_arm = std::min(p.crease_arm, 0.5 * parts.narrowest);
  if (parts.narrowest > 0)
    p.convex.patch_size = std::min(p.convex.patch_size, 0.5 * parts.narrowest);
  if (parts.smallest_face > 0)
    p.min_segment_area = std::min(p.min_segment_area, 0.25 * parts.smallest_face);
  if (parts.largest > 0) p.max_height = std::max(p.max_height, 1.2 * parts.largest);
  return p;
}

Segmentation SegmentScene(const core::DepthImage& depth, const core::CameraIntrinsics& k,
                          const core::Pose& X_CK, const SegmentationParams& p,
                          const core::GrayImage* gray) {
  core::ThrowInputErrorUnless(p.method == "convex" || p.method == "lccp" || p.method == "crease",
                              "the segmentation method must be convex, lccp or crease, not '" +
                                  p.method + "'");
  Segmentation out;
  out.method = p.method;
  detail::DepthGrid g = detail::MakeDepthGrid(depth, k);
  out.segment_labels = core::Image<int32_t>(g.width, g.height, 0);
  if (g.count < 3) {
    out.reason = "no valid depth pixels";
    return out;
  }
  g.ToCell(X_CK);
  const detail::Continuity continuous(g, p.sensor, p.max_surface_slope_deg);
  detail::Support support = detail::FindSupport(g, continuous, p);
  out.reason = support.reason;
  if (!support.found) {
    if (!p.without_support) return out;
    support = detail::NoSupport(g);  // a bin, a wall: every valid point, no plane under it
    out.reason += "; segmented without a support plane";
  } else {
    out.belt_found = true;
    out.plane = support.plane;
    out.plane_inliers = support.inliers;
    out.plane_rms = support.rms;
  }
  if (support.candidates == 0) return out;
  const detail::PixelGroups groups =
      p.method == "crease"   ? detail::CreaseSurfaces(g, continuous, support, p, out)
      : p.method == "convex" ? detail::ConvexSegments(g, continuous, support, p, X_CK, gray,
                                                            &out.crease_noise)
                             : detail::LccpSegments(g, support, p);
  detail::EmitClusters(g, support, groups, p, X_CK, out);
  if (!support.found) return out;
  const std::vector<SegmentSupport> relations =
      SupportRelations(out.segment_labels, static_cast<int>(out.segments.size()), g.P,
                       support.height, support.plane.head<3>(), support.rms, p.support);
  for (size_t s = 0; s < out.segments.size(); ++s) out.segments[s].support = relations[s];
  return out;
}

}  // namespace stablegrasp::perception
