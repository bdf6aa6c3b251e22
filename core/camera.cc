#include "core/camera.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/error.h"

namespace stablegrasp::core {

bool CameraIntrinsics::distorted() const {
  for (double d : distortion)
    if (d != 0) return true;
  return false;
}

Eigen::Matrix3d CameraIntrinsics::K() const {
  Eigen::Matrix3d k;
  k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return k;
}

namespace {
Eigen::Vector2d Distort(const std::array<double, 5>& d, const Eigen::Vector2d& x) {
  const double r2 = x.squaredNorm();
  const double radial = 1 + r2 * (d[0] + r2 * (d[1] + r2 * d[4]));
  return {x.x() * radial + 2 * d[2] * x.x() * x.y() + d[3] * (r2 + 2 * x.x() * x.x()),
          x.y() * radial + d[2] * (r2 + 2 * x.y() * x.y()) + 2 * d[3] * x.x() * x.y()};
}
}  // namespace

Eigen::Vector2d CameraIntrinsics::Project(const Eigen::Vector3d& p) const {
  Eigen::Vector2d x(p.x() / p.z(), p.y() / p.z());
  if (distorted()) x = Distort(distortion, x);
  return {fx * x.x() + cx, fy * x.y() + cy};
}

Eigen::Vector3d CameraIntrinsics::Ray(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector2d xd((pixel.x() - cx) / fx, (pixel.y() - cy) / fy);
  Eigen::Vector2d x = xd;
  if (distorted()) {
    for (int i = 0; i < 20; ++i)
      x -= Distort(distortion, x) - xd;  // fixed point, converges for mild distortion
  }
  return {x.x(), x.y(), 1.0};
}

void CameraIntrinsics::Validate() const {
  ThrowInputErrorUnless(width > 0 && height > 0, "camera size must be positive");
  ThrowInputErrorUnless(std::isfinite(fx) && std::isfinite(fy) && fx > 0 && fy > 0,
                        "camera focal lengths must be positive");
  ThrowInputErrorUnless(std::isfinite(cx) && std::isfinite(cy),
                        "camera principal point must be finite");
  for (double d : distortion)
    ThrowInputErrorUnless(std::isfinite(d), "camera distortion must be finite");
}

CameraIntrinsics CameraIntrinsics::Preset(const std::string& name) {
  CameraIntrinsics k;
  if (name == "640x480") return k;
  if (name == "1280x720") {
    k.width = 1280, k.height = 720, k.fx = k.fy = 910, k.cx = 639.5, k.cy = 359.5;
    return k;
  }
  throw InputError("unknown camera preset '" + name + "': use 640x480 or 1280x720");
}

std::string CameraIntrinsics::Mismatch(const CameraIntrinsics& o, double tolerance) const {
  auto close = [&](double a, double b) {
    return std::abs(a - b) <= tolerance * std::max(1.0, std::abs(b));
  };
  auto size = [](const CameraIntrinsics& c) {
    return std::to_string(c.width) + "x" + std::to_string(c.height);
  };
  if (width != o.width || height != o.height) return "image size " + size(o) + " vs " + size(*this);
  if (!close(o.fx, fx) || !close(o.fy, fy) || !close(o.cx, cx) || !close(o.cy, cy)) {
    char buf[200];
    std::snprintf(buf, sizeof(buf), "fx %.1f fy %.1f cx %.1f cy %.1f vs fx %.1f fy %.1f cx %.1f cy %.1f",
                  o.fx, o.fy, o.cx, o.cy, fx, fy, cx, cy);
    return buf;
  }
  return {};
}

}  // namespace stablegrasp::core
