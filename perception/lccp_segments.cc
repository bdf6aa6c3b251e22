// PCL's supervoxels and LCCP (Stein et al. 2014) over the points above the support plane: the
// baseline the "convex" segmenter is measured against (segmenter "lccp"). PCL stays in this file.

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/segmentation/lccp_segmentation.h>
#include <pcl/segmentation/supervoxel_clustering.h>

#include <map>
#include <set>

#include "perception/segmenters.h"

namespace stablegrasp::perception::detail {

PixelGroups LccpSegments(const DepthGrid& g, const Support& support,
                         const SegmentationParams& p) {
  using PointT = pcl::PointXYZRGBA;
  const LccpParams& lp = p.lccp;
  auto cloud = std::make_shared<pcl::PointCloud<PointT>>();
  std::vector<size_t> pixel;
  for (size_t i = 0; i < g.size(); ++i) {
    if (!support.above[i]) continue;
    const Eigen::Vector3f q = (g.z[i] * g.rays[i]).cast<float>();  // camera frame
    PointT pt;
    pt.x = q.x(), pt.y = q.y(), pt.z = q.z();
    pt.rgba = 0;
    cloud->push_back(pt);
    pixel.push_back(i);
  }
  PixelGroups groups;
  groups.segment.assign(g.size(), -1), groups.cluster.assign(g.size(), -1);
  if (cloud->empty()) return groups;
  pcl::SupervoxelClustering<PointT> super(static_cast<float>(lp.voxel_size),
                                          static_cast<float>(lp.seed_size));
  super.setUseSingleCameraTransform(true);
  super.setInputCloud(cloud);
  super.setColorImportance(0);
  super.setSpatialImportance(1);
  super.setNormalImportance(static_cast<float>(lp.normal_importance));
  std::map<std::uint32_t, pcl::Supervoxel<PointT>::Ptr> supervoxels;
  super.extract(supervoxels);
  std::multimap<std::uint32_t, std::uint32_t> adjacency;
  super.getSupervoxelAdjacency(adjacency);
  pcl::LCCPSegmentation<PointT> lccp;
  lccp.setConcavityToleranceThreshold(static_cast<float>(lp.concavity_tolerance_deg));
  lccp.setSanityCheck(lp.sanity_check);
  lccp.setSmoothnessCheck(true, static_cast<float>(lp.voxel_size),
                          static_cast<float>(lp.seed_size), 0.1f);
  lccp.setKFactor(0);
  lccp.setInputSupervoxels(supervoxels, adjacency);
  lccp.setMinSegmentSize(static_cast<unsigned>(lp.min_supervoxels));
  lccp.segment();
  pcl::PointCloud<pcl::PointXYZL>::Ptr labelled = super.getLabeledCloud();
  lccp.relabelCloud(*labelled);
  std::map<std::uint32_t, std::set<std::uint32_t>> segment_adjacency;
  lccp.getSegmentAdjacencyMap(segment_adjacency);
  std::map<std::uint32_t, int> id;
  for (const auto& [s, near] : segment_adjacency) id.emplace(s, static_cast<int>(id.size()));
  for (const auto& pt : *labelled) id.emplace(pt.label, static_cast<int>(id.size()));
  UnionFind connected(static_cast<int>(id.size()));
  for (const auto& [s, near] : segment_adjacency)
    for (std::uint32_t t : near) connected.Unite(id.at(s), id.at(t));
  for (size_t k = 0; k < pixel.size(); ++k) {
    const std::uint32_t l = (*labelled)[k].label;
    if (l == 0) continue;
    groups.segment[pixel[k]] = id.at(l);
    groups.cluster[pixel[k]] = connected.Find(id.at(l));
  }
  return groups;
}

}  // namespace stablegrasp::perception::detail
