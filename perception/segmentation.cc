#include "perception/segmentation.h"

#include <pcl/ModelCoefficients.h>
#include <pcl/features/normal_3d.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace stablegrasp::perception {
namespace {

pcl::PointCloud<pcl::PointXYZ>::Ptr ToPcl(const core::Points3& pts) {
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  cloud->reserve(static_cast<size_t>(pts.cols()));
  for (Eigen::Index i = 0; i < pts.cols(); ++i)
    cloud->push_back(pcl::PointXYZ(static_cast<float>(pts(0, i)), static_cast<float>(pts(1, i)),
                                   static_cast<float>(pts(2, i))));
  return cloud;
}

}  // namespace

Segmentation SegmentScene(const Cloud& cloud_C, const Eigen::Vector3d& camera_C,
                          const SegmentationParams& p) {
  Segmentation out;
  if (cloud_C.size() < 3) {
    out.reason = "no valid depth pixels";
    return out;
  }
  // Only finite points reach PCL (its clustering asserts on NaNs); DepthToCloud guarantees it.
  // The plane is fitted on an even subsample (a few 10^4 points fix it as well as 3 x 10^5).
  const int stride = std::max(1, cloud_C.size() / 30000);
  core::Points3 sample(3, (cloud_C.size() + stride - 1) / stride);
  for (int i = 0, j = 0; i < cloud_C.size(); i += stride) sample.col(j++) = cloud_C.points.col(i);
  const auto all = ToPcl(sample);

  // The belt: the dominant plane whose normal is within max_plane_tilt of the cell's z.
  pcl::SACSegmentation<pcl::PointXYZ>
      sac;  // deterministic: PCL seeds its generator with a constant
  sac.setOptimizeCoefficients(true);
  sac.setModelType(pcl::SACMODEL_PERPENDICULAR_PLANE);
  sac.setAxis(Eigen::Vector3f::UnitZ());
  sac.setEpsAngle(p.max_plane_tilt_deg * std::numbers::pi / 180);
  sac.setMethodType(pcl::SAC_RANSAC);
  sac.setDistanceThreshold(p.plane_distance);
  sac.setMaxIterations(p.ransac_iterations);
  sac.setInputCloud(all);
  pcl::ModelCoefficients coefficients;
  pcl::PointIndices inliers;
  sac.segment(inliers, coefficients);
  if (inliers.indices.size() <
          static_cast<size_t>(std::max(30, static_cast<int>(sample.cols()) / 20)) ||
      coefficients.values.size() != 4) {
    out.reason = "no belt plane in view (no near-horizontal plane with enough support)";
    return out;
  }
  Eigen::Vector4d plane(coefficients.values[0], coefficients.values[1], coefficients.values[2],
                        coefficients.values[3]);
  plane /= plane.head<3>().norm();
  if (plane.z() < 0) plane = -plane;
  out.plane = plane;
  out.plane_inliers = 0;
  for (int i = 0; i < cloud_C.size(); ++i)
    out.plane_inliers +=
        std::abs(plane.head<3>().dot(cloud_C.points.col(i)) + plane.w()) <= p.plane_distance ? 1
                                                                                             : 0;
  out.belt_found = true;

  // Above the belt and inside it.
  std::vector<int> kept;
  for (int i = 0; i < cloud_C.size(); ++i) {
    const Eigen::Vector3d q = cloud_C.points.col(i);
    const double h = plane.head<3>().dot(q) + plane.w();
    if (h < p.min_height || h > p.max_height) continue;
    if (std::abs(q.y()) > p.belt_half_width || std::abs(q.x()) > p.belt_half_length) continue;
    kept.push_back(i);
  }
  if (kept.empty()) {
    out.reason = "nothing on the belt";
    return out;
  }
  Cloud above = Subset(cloud_C, kept);
  const auto above_pcl = ToPcl(above.points);
  core::Points3 squashed = above.points;
  squashed.row(2) *= p.cluster_z_scale;
  const auto squashed_pcl = ToPcl(squashed);
  auto squashed_tree = std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>();
  squashed_tree->setInputCloud(squashed_pcl);
  pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
  ec.setClusterTolerance(p.cluster_tolerance);
  ec.setMinClusterSize(p.min_cluster_points);
  ec.setMaxClusterSize(p.max_cluster_points);
  ec.setSearchMethod(squashed_tree);
  ec.setInputCloud(squashed_pcl);
  std::vector<pcl::PointIndices> clusters;
  ec.extract(clusters);  // sorted largest first
  if (clusters.empty()) {
    out.reason = "nothing on the belt";
    return out;
  }

  // Normals over all kept points (neighbours across a cluster border are rare at this radius),
  // turned towards the camera.
  auto tree = std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>();
  tree->setInputCloud(above_pcl);
  pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
  ne.setInputCloud(above_pcl);
  ne.setSearchMethod(tree);
  ne.setRadiusSearch(p.normal_radius);
  ne.setViewPoint(static_cast<float>(camera_C.x()), static_cast<float>(camera_C.y()),
                  static_cast<float>(camera_C.z()));
  pcl::PointCloud<pcl::Normal> normals;
  ne.compute(normals);
  above.normals.resize(3, above.size());
  for (int i = 0; i < above.size(); ++i) {
    const auto& n = normals[static_cast<size_t>(i)];
    Eigen::Vector3d v(n.normal_x, n.normal_y, n.normal_z);
    if (!v.allFinite() || v.norm() < 0.5)
      v = (camera_C - above.points.col(i)).normalized();  // too few neighbours
    above.normals.col(i) = v.normalized();
  }
  for (const auto& c : clusters) out.clusters.push_back(Subset(above, c.indices));
  return out;
}

}  // namespace stablegrasp::perception
