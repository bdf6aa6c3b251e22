#include "grasp/depth_clearance.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <unordered_map>

#include "core/error.h"
#include "grasp/friction_cone.h"

namespace stablegrasp::grasp {

bool DepthClearance::clear() const { return first_blocked() < 0; }

int DepthClearance::first_blocked() const {
  for (size_t i = 0; i < blocked_samples.size(); ++i)
    if (blocked_samples[i] >= min_samples) return static_cast<int>(i);
  return -1;
}

namespace {

/// The model scene's depth (z in the camera, 0 for nothing) at pixels, cast on demand and kept.
class RenderedPixels {
 public:
  RenderedPixels(const geometry::Raycaster& scene, const core::CameraIntrinsics& camera,
                 const core::Pose& X_CK)
      : scene_(scene), camera_(camera), X_CK_(X_CK) {}
  float at(int x, int y) {
    const int key = y * camera_.width + x;
    const auto it = cache_.find(key);
    if (it != cache_.end()) return it->second;
    Eigen::Matrix3Xf origin(3, 1), direction(3, 1);
    origin.col(0) = X_CK_.translation().cast<float>();
    direction.col(0) = (X_CK_.linear() * camera_.Ray({x, y})).cast<float>();
    scene_.Cast(origin, direction, hits_);
    // The ray has unit depth (z = 1 in the camera), so the hit distance is the depth.
    const float z = hits_[0].geometry >= 0 ? hits_[0].distance : 0.0f;
    cache_.emplace(key, z);
    return z;
  }
  int cast() const { return static_cast<int>(cache_.size()); }

 private:
  const geometry::Raycaster& scene_;
  const core::CameraIntrinsics& camera_;
  core::Pose X_CK_;
  std::unordered_map<int, float> cache_;
  std::vector<geometry::RayHit> hits_;
};

}  // namespace

DepthClearance CheckDepthClearance(const core::DepthImage& depth,
                                   const core::CameraIntrinsics& camera, const core::Pose& X_CK,
                                   const geometry::Raycaster& model_scene,
                                   const core::SurfaceNodes& contacts_C,
                                   const core::Points3& free_path,
                                   const FingertipParams& fingertip,
                                   const DepthClearanceParams& p) {
  core::ThrowInputErrorUnless(depth.width == camera.width && depth.height == camera.height,
                              "depth clearance: the depth image does not match the camera");
  core::ThrowInputErrorUnless(free_path.cols() == contacts_C.positions.cols(),
                              "depth clearance: contacts and approaches differ in number");
  core::ThrowInputErrorUnless(fingertip.radius > 0 && fingertip.approach_distance > 0,
                              "depth clearance: fingertip radius and approach distance must be > 0");
  core::ThrowInputErrorUnless(p.tolerance > 0 && p.step > 0 && p.min_pixels >= 1 &&
                                  p.min_pixels <= 9 && p.min_samples >= 1,
                              "depth clearance: tolerance and step > 0, min_pixels in 1..9, "
                              "min_samples >= 1");
  DepthClearance out;
  out.min_samples = p.min_samples;
  out.blocked_samples.assign(static_cast<size_t>(contacts_C.positions.cols()), 0);
  RenderedPixels rendered(model_scene, camera, X_CK);
  const core::Pose X_KC = X_CK.inverse();
  auto unexplained = [&](int x, int y) {
    const float measured = depth.at(x, y);
    if (!(measured > 0)) return false;
    const float model = rendered.at(x, y);
    return model <= 0 || measured < model - p.tolerance;
  };
  constexpr int kRing = 8;
  // The volume the fingertip sweeps: the capsule out along the path (its axis and a ring at the
  // radius plus the clearance it keeps from other products), and the half of the sphere that
  // leads onto the contact (two rings of its cap).
  const double r = fingertip.radius, ring = r + fingertip.neighbour_clearance;
  auto test = [&](Eigen::Index f, const Eigen::Vector3d& q_C) {
    const Eigen::Vector3d q_K = X_KC * q_C;
    if (q_K.z() <= 0) return;
    const Eigen::Vector2d px = camera.Project(q_K);
    const int x = static_cast<int>(std::lround(px.x())), y = static_cast<int>(std::lround(px.y()));
    if (x < 1 || y < 1 || x >= camera.width - 1 || y >= camera.height - 1) return;
    ++out.samples;
    // At or behind the measured surface there, and in front of the modelled one.
    const float measured = depth.at(x, y), model = rendered.at(x, y);
    if (!(measured > 0) || q_K.z() < measured - 0.0005) return;
    if (model > 0 && q_K.z() >= model - p.tolerance) return;
    int count = 0;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) count += unexplained(x + dx, y + dy) ? 1 : 0;
    if (count >= p.min_pixels) ++out.blocked_samples[static_cast<size_t>(f)];
  };
  for (Eigen::Index f = 0; f < contacts_C.positions.cols(); ++f) {
    const Eigen::Vector3d d = free_path.col(f).normalized();
    const Eigen::Vector3d u = TangentOf(d), v = d.cross(u);
    const Eigen::Vector3d centre =
        contacts_C.positions.col(f) + r * contacts_C.normals.col(f).normalized();
    const int steps = static_cast<int>(std::ceil(fingertip.approach_distance / p.step));
    for (int s = 0; s <= steps; ++s) {
      const Eigen::Vector3d axis = centre + (fingertip.approach_distance * s / steps) * d;
      test(f, axis);
      for (int k = 0; k < kRing; ++k) {
        const double a = 2 * std::numbers::pi * k / kRing;
        test(f, axis + ring * (std::cos(a) * u + std::sin(a) * v));
      }
    }
    for (const double polar : {std::numbers::pi / 4, std::numbers::pi * 3 / 8})
      for (int k = 0; k < kRing; ++k) {
        const double a = 2 * std::numbers::pi * (k + 0.5) / kRing;
        test(f, centre + r * (std::sin(polar) * (std::cos(a) * u + std::sin(a) * v) -
                              std::cos(polar) * d));
      }
  }
  out.pixels_rendered = rendered.cast();
  return out;
}

}  // namespace stablegrasp::grasp
