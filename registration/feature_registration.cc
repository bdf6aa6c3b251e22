#include "registration/feature_registration.h"

#include <cstdlib>
#include <mutex>

#include <pcl/features/fpfh.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_types.h>
#include <pcl/registration/sample_consensus_prerejective.h>
#include <pcl/search/kdtree.h>

namespace stablegrasp::registration {
namespace {

using PointN = pcl::PointNormal;

pcl::PointCloud<PointN>::Ptr ToPcl(const core::Points3& p, const core::Points3& n) {
  auto c = pcl::make_shared<pcl::PointCloud<PointN>>();
  c->resize(static_cast<size_t>(p.cols()));
  for (Eigen::Index i = 0; i < p.cols(); ++i) {
    PointN& q = (*c)[static_cast<size_t>(i)];
    q.x = static_cast<float>(p(0, i)), q.y = static_cast<float>(p(1, i)),
    q.z = static_cast<float>(p(2, i));
    q.normal_x = static_cast<float>(n(0, i)), q.normal_y = static_cast<float>(n(1, i)),
    q.normal_z = static_cast<float>(n(2, i));
  }
  return c;
}

}  // namespace

PointFeatures ComputeFeatures(const core::Points3& points, const core::Points3& normals,
                              const FeatureParams& params) {
  PointFeatures out;
  if (points.cols() == 0 || normals.cols() != points.cols()) return out;
  auto cloud = ToPcl(points, normals);
  auto thin = pcl::make_shared<pcl::PointCloud<PointN>>();
  pcl::VoxelGrid<PointN> grid;
  grid.setInputCloud(cloud);
  const float leaf = static_cast<float>(params.voxel);
  grid.setLeafSize(leaf, leaf, leaf);
  grid.filter(*thin);
  for (auto& q : *thin) {  // the voxel average of unit normals is shorter than one
    const Eigen::Vector3f n = q.getNormalVector3fMap();
    if (n.norm() > 1e-6f) q.getNormalVector3fMap() = n.normalized();
  }
  pcl::FPFHEstimation<PointN, PointN, pcl::FPFHSignature33> fpfh;
  fpfh.setInputCloud(thin);
  fpfh.setInputNormals(thin);
  fpfh.setSearchMethod(pcl::make_shared<pcl::search::KdTree<PointN>>());
  fpfh.setRadiusSearch(params.feature_radius);
  pcl::PointCloud<pcl::FPFHSignature33> features;
  fpfh.compute(features);
  std::vector<size_t> keep;
  for (size_t i = 0; i < features.size(); ++i) {
    const float* h = features[i].histogram;
    bool finite = true;
    float sum = 0;
    for (int b = 0; b < 33; ++b) finite &= std::isfinite(h[b]), sum += h[b];
    if (finite && sum > 0) keep.push_back(i);
  }
  const Eigen::Index n = static_cast<Eigen::Index>(keep.size());
  out.points.resize(3, n), out.normals.resize(3, n), out.fpfh.resize(33, n);
  for (Eigen::Index k = 0; k < n; ++k) {
    const size_t i = keep[static_cast<size_t>(k)];
    out.points.col(k) = (*thin)[i].getVector3fMap().cast<double>();
    out.normals.col(k) = (*thin)[i].getNormalVector3fMap().cast<double>();
    out.fpfh.col(k) = Eigen::Map<const Eigen::Matrix<float, 33, 1>>(features[i].histogram);
  }
  return out;
}

std::vector<FeatureAlignment> AlignFeatures(const PointFeatures& source,
                                            const PointFeatures& target,
                                            const FeatureAlignParams& params) {
  std::vector<FeatureAlignment> out;
  if (source.points.cols() < 3 || target.points.cols() < 3) return out;
  auto to_features = [](const PointFeatures& f) {
    auto c = pcl::make_shared<pcl::PointCloud<pcl::FPFHSignature33>>();
    c->resize(static_cast<size_t>(f.fpfh.cols()));
    for (Eigen::Index i = 0; i < f.fpfh.cols(); ++i)
      Eigen::Map<Eigen::Matrix<float, 33, 1>>((*c)[static_cast<size_t>(i)].histogram) =
          f.fpfh.col(i);
    return c;
  };
  pcl::SampleConsensusPrerejective<PointN, PointN, pcl::FPFHSignature33> align;
  align.setInputSource(ToPcl(source.points, source.normals));
  align.setSourceFeatures(to_features(source));
  align.setInputTarget(ToPcl(target.points, target.normals));
  align.setTargetFeatures(to_features(target));
  align.setNumberOfSamples(3);
  align.setCorrespondenceRandomness(params.correspondence_randomness);
  align.setSimilarityThreshold(static_cast<float>(params.similarity_threshold));
  align.setMaxCorrespondenceDistance(params.inlier_distance);
  align.setInlierFraction(static_cast<float>(params.min_inlier_fraction));
  // The iterations run in `runs` parts with seeds seed, seed + 1, ... (stopping early once the
  // deadline has passed); each part's alignment is a candidate: RANSAC's own inlier count does not
  // tell a part from its flipped twin as well as the caller's verification does.
  const int runs = std::max(1, params.runs);
  align.setMaximumIterations(std::max(1, params.iterations / runs));
  // PCL draws its samples with std::rand, one state for the process: images localized on
  // several threads at once take turns here, so that each run's draws follow its own seed.
  static std::mutex rand_state;
  const std::lock_guard<std::mutex> lock(rand_state);
  for (int c = 0; c < runs; ++c) {
    if (c > 0 && core::Past(params.deadline)) break;
    std::srand(params.seed + static_cast<unsigned>(c));
    pcl::PointCloud<PointN> aligned;
    align.align(aligned);
    if (!align.hasConverged()) continue;
    FeatureAlignment a;
    a.converged = true;
    a.X_TS.matrix() = align.getFinalTransformation().cast<double>();
    a.inlier_fraction = static_cast<double>(align.getInliers().size()) /
                        static_cast<double>(source.points.cols());
    out.push_back(a);
  }
  return out;
}

}  // namespace stablegrasp::registration
