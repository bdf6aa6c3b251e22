#include "perception/point_cloud.h"

#include <cmath>

#include "core/error.h"

namespace stablegrasp::perception {

void CheckDepthSize(const core::DepthImage& depth, const core::CameraIntrinsics& k) {
  k.Validate();
  core::ThrowInputErrorUnless(depth.width == k.width && depth.height == k.height,
                              "depth image is " + std::to_string(depth.width) + "x" +
                                  std::to_string(depth.height) + " but the intrinsics are for " +
                                  std::to_string(k.width) + "x" + std::to_string(k.height));
}

Cloud DepthToCloud(const core::DepthImage& depth, const core::CameraIntrinsics& k) {
  CheckDepthSize(depth, k);
  std::vector<int> pixels;
  for (int i = 0; i < static_cast<int>(depth.data.size()); ++i) {
    const float z = depth.data[static_cast<size_t>(i)];
    if (std::isfinite(z) && z > 0) pixels.push_back(i);
  }
  Cloud c;
  c.pixels = pixels;
  c.points.resize(3, static_cast<Eigen::Index>(pixels.size()));
  for (size_t j = 0; j < pixels.size(); ++j) {
    const int x = pixels[j] % k.width, y = pixels[j] / k.width;
    c.points.col(static_cast<Eigen::Index>(j)) =
        static_cast<double>(depth.data[static_cast<size_t>(pixels[j])]) * k.Ray({x, y});
  }
  return c;
}

Cloud Transform(const Cloud& in, const core::Pose& X_AB) {
  Cloud out;
  out.pixels = in.pixels;
  out.points = (X_AB.linear() * in.points).colwise() + X_AB.translation();
  if (in.normals.cols() > 0) out.normals = X_AB.linear() * in.normals;
  return out;
}

Cloud Subset(const Cloud& in, const std::vector<int>& indices) {
  Cloud out;
  out.points.resize(3, static_cast<Eigen::Index>(indices.size()));
  if (in.normals.cols() > 0) out.normals.resize(3, static_cast<Eigen::Index>(indices.size()));
  for (size_t j = 0; j < indices.size(); ++j) {
    const auto i = static_cast<Eigen::Index>(indices[j]);
    out.points.col(static_cast<Eigen::Index>(j)) = in.points.col(i);
    if (in.normals.cols() > 0) out.normals.col(static_cast<Eigen::Index>(j)) = in.normals.col(i);
    out.pixels.push_back(in.pixels[static_cast<size_t>(i)]);
  }
  return out;
}

Cloud Concatenate(const Cloud& a, const Cloud& b) {
  Cloud out;
  out.points.resize(3, a.points.cols() + b.points.cols());
  out.points << a.points, b.points;
  if (a.normals.cols() == a.points.cols() && b.normals.cols() == b.points.cols() &&
      a.normals.cols() + b.normals.cols() > 0) {
    out.normals.resize(3, out.points.cols());
    out.normals << a.normals, b.normals;
  }
  out.pixels = a.pixels;
  out.pixels.insert(out.pixels.end(), b.pixels.begin(), b.pixels.end());
  return out;
}

}  // namespace stablegrasp::perception
