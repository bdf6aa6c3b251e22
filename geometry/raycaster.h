#pragma once
/// @file Ray casting against triangle meshes placed in the cell (Embree, confined to raycaster.cc).

#include <array>
#include <functional>
#include <limits>
#include <memory>
#include <vector>

#include "core/camera.h"
#include "core/image.h"
#include "core/types.h"

namespace stablegrasp::geometry {

/// One ray-cast result. geometry < 0 means no hit.
struct RayHit {
  float distance{0};  ///< Along the (not necessarily unit) direction: p = o + distance * d.
  int geometry{-1};   ///< Id returned by Raycaster::Add.
  int triangle{-1};
  /// Unit geometric normal in the cell frame, outward for an outward-oriented mesh (a ray leaving
  /// a solid sees it along its direction); a test pins this convention.
  Eigen::Vector3f normal{0, 0, 0};
};

/// Reusable, expensive state: an Embree scene of meshes in the cell frame, built once and then
/// queried by const methods. Single-threaded (one Embree thread), so results are reproducible.
class Raycaster {
 public:
  Raycaster();
  ~Raycaster();
  Raycaster(const Raycaster&) = delete;
  Raycaster& operator=(const Raycaster&) = delete;

  /// Adds `mesh` (object frame) posed at X_CO; returns its geometry id (0, 1, 2, ...).
  int Add(const core::TriangleMesh& mesh, const core::Pose& X_CO);
  /// Builds the acceleration structure; call after the last Add and before casting.
  void Commit();

  /// Casts rays (cell frame) from `tnear` to `tfar` along them (a short tfar ends Embree's
  /// traversal early). `hits` is resized to `origins.cols()`.
  void Cast(const Eigen::Matrix3Xf& origins, const Eigen::Matrix3Xf& directions,
            std::vector<RayHit>& hits, float tnear = 0.0f,
            float tfar = std::numeric_limits<float>::infinity()) const;

  /// Casts 16 rays sharing one origin as a SIMD packet (4 x 4 pixel tiles are coherent);
  /// `count` <= 16 of them are valid.
  void CastPacket16(const Eigen::Vector3f& origin, const Eigen::Matrix<float, 3, 16>& directions,
                    int count, std::array<RayHit, 16>& hits) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// What a camera sees: z-depth and the geometry id per pixel, and the cosine of the incidence
/// angle.
struct RenderedView {
  core::DepthImage depth;            ///< m along the optical axis; 0 where nothing is hit.
  core::LabelImage labels;           ///< Geometry id per pixel, -1 for no hit.
  core::Image<float> cos_incidence;  ///< |cos| between the pixel ray and the surface normal.
};

/// A pixel rectangle [x0, x1) x [y0, y1).
struct PixelBox {
  int x0{0}, y0{0}, x1{0}, y1{0};
};

/// The pixels that every `stride`-th point of `points_A` (frame A) projects to, for a camera at
/// X_AK, grown by `margin` and clamped to the image; the whole image when a point is behind the
/// camera.
PixelBox ProjectedBox(const core::CameraIntrinsics& camera, const core::Pose& X_AK,
                      const core::Points3& points_A, int margin, int stride = 1);

/// Casts the pixel rays of a camera at X_AK over `box` (every `stride`-th pixel in x and y, from
/// its corner) against `scene` (built in frame A) and calls hit(x, y, ray_hit) for every pixel
/// that hits; ray_hit.distance is the depth (z in the camera).
void CastPixelBox(const Raycaster& scene, const core::CameraIntrinsics& camera,
                  const core::Pose& X_AK, const PixelBox& box,
                  const std::function<void(int, int, const RayHit&)>& hit, int stride = 1);

/// Renders the view of a camera at X_CK (pixel centres; distortion respected through Ray()).
RenderedView RenderView(const Raycaster& scene, const core::CameraIntrinsics& camera,
                        const core::Pose& X_CK);
/// The same into `view`, reusing its memory when the size matches (for repeated renders).
void RenderView(const Raycaster& scene, const core::CameraIntrinsics& camera,
                const core::Pose& X_CK, RenderedView& view);

}  // namespace stablegrasp::geometry
