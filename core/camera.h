#pragma once
/// @file Pinhole camera intrinsics with optional Brown-Conrady distortion (OpenCV's model and
/// convention: x right, y down, z forward; pixel centres at integer coordinates).

#include <Eigen/Core>
#include <array>
#include <string>

namespace stablegrasp::core {

struct CameraIntrinsics {
  int width{640};
  int height{480};
  double fx{570}, fy{570}, cx{319.5}, cy{239.5};
  std::array<double, 5> distortion{0, 0, 0, 0, 0};  ///< k1, k2, p1, p2, k3.

  bool distorted() const;
  Eigen::Matrix3d K() const;
  /// Pixel of a point in the camera frame (z > 0), distortion applied.
  Eigen::Vector2d Project(const Eigen::Vector3d& p_K) const;
  /// Unit-depth ray (x, y, 1) through a pixel, distortion removed (iteratively).
  Eigen::Vector3d Ray(const Eigen::Vector2d& pixel) const;
  /// @throws InputError for a non-positive size or focal length, or non-finite values.
  void Validate() const;
  /// "640x480" (Kinect-like, 570 px focal) or "1280x720" (RealSense-like, 910 px focal).
  static CameraIntrinsics Preset(const std::string& name);
  /// Why a calibration made with `other` cannot serve this camera ("" when it can): a different
  /// image size, or focal lengths or principal point off by more than `tolerance` (relative).
  std::string Mismatch(const CameraIntrinsics& other, double tolerance = 0.005) const;
};

}  // namespace stablegrasp::core
