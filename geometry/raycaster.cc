#include "geometry/raycaster.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace stablegrasp::geometry {

struct Raycaster::Impl {
  RTCDevice device{nullptr};
  RTCScene scene{nullptr};
  int count{0};
  Impl() {
    device = rtcNewDevice("threads=1");
    if (device == nullptr) throw std::runtime_error("cannot create an Embree device");
    scene = rtcNewScene(device);
    rtcSetSceneBuildQuality(scene, RTC_BUILD_QUALITY_HIGH);
  }
  ~Impl() {
    rtcReleaseScene(scene);
    rtcReleaseDevice(device);
  }
};

Raycaster::Raycaster() : impl_(std::make_unique<Impl>()) {}
Raycaster::~Raycaster() = default;

int Raycaster::Add(const core::TriangleMesh& mesh, const core::Pose& X_CO) {
  RTCGeometry geom = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
  const auto nv = static_cast<size_t>(mesh.vertices.cols());
  const auto nf = static_cast<size_t>(mesh.faces.cols());
  auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0,
                                                        RTC_FORMAT_FLOAT3, 3 * sizeof(float), nv));
  auto* f = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
      geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), nf));
  for (size_t i = 0; i < nv; ++i) {
    const Eigen::Vector3d p = X_CO * mesh.vertices.col(static_cast<Eigen::Index>(i));
    for (int k = 0; k < 3; ++k) v[3 * i + static_cast<size_t>(k)] = static_cast<float>(p[k]);
  }
  for (size_t i = 0; i < nf; ++i)
    for (int k = 0; k < 3; ++k)
      f[3 * i + static_cast<size_t>(k)] =
          static_cast<unsigned>(mesh.faces(k, static_cast<Eigen::Index>(i)));
  rtcCommitGeometry(geom);
  rtcAttachGeometryByID(impl_->scene, geom, static_cast<unsigned>(impl_->count));
  rtcReleaseGeometry(geom);
  return impl_->count++;
}

void Raycaster::Commit() { rtcCommitScene(impl_->scene); }

void Raycaster::Cast(const Eigen::Matrix3Xf& o, const Eigen::Matrix3Xf& d,
                     std::vector<RayHit>& hits, float tnear, float tfar) const {
  const auto n = static_cast<size_t>(o.cols());
  hits.assign(n, RayHit{});
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  constexpr size_t kBatch = 64;
  RTCRayHit batch[kBatch];
  for (size_t start = 0; start < n; start += kBatch) {
    const size_t m = std::min(kBatch, n - start);
    for (size_t i = 0; i < m; ++i) {
      RTCRayHit& rh = batch[i];
      const auto c = static_cast<Eigen::Index>(start + i);
      rh.ray.org_x = o(0, c), rh.ray.org_y = o(1, c), rh.ray.org_z = o(2, c);
      rh.ray.dir_x = d(0, c), rh.ray.dir_y = d(1, c), rh.ray.dir_z = d(2, c);
      rh.ray.tnear = tnear;
      rh.ray.tfar = tfar;
      rh.ray.mask = 0xFFFFFFFFu;  // this Embree build has ray masks: mask 0 would hit nothing
      rh.ray.time = 0;
      rh.ray.flags = 0;
      rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
      rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    }
    rtcIntersect1M(impl_->scene, &context, batch, static_cast<unsigned>(m), sizeof(RTCRayHit));
    for (size_t i = 0; i < m; ++i) {
      const RTCRayHit& rh = batch[i];
      if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;
      RayHit& h = hits[start + i];
      h.distance = rh.ray.tfar;
      h.geometry = static_cast<int>(rh.hit.geomID);
      h.triangle = static_cast<int>(rh.hit.primID);
      h.normal = Eigen::Vector3f(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z).normalized();
    }
  }
}

void Raycaster::CastPacket16(const Eigen::Vector3f& origin, const Eigen::Matrix<float, 3, 16>& d,
                             int count, std::array<RayHit, 16>& hits) const {
  alignas(64) RTCRayHit16 rh;
  alignas(64) int valid[16];
  for (int i = 0; i < 16; ++i) {
    valid[i] = i < count ? -1 : 0;
    rh.ray.org_x[i] = origin.x(), rh.ray.org_y[i] = origin.y(), rh.ray.org_z[i] = origin.z();
    rh.ray.dir_x[i] = d(0, i), rh.ray.dir_y[i] = d(1, i), rh.ray.dir_z[i] = d(2, i);
    rh.ray.tnear[i] = 0.0f;
    rh.ray.tfar[i] = std::numeric_limits<float>::infinity();
    rh.ray.mask[i] = 0xFFFFFFFFu;
    rh.ray.time[i] = 0;
    rh.ray.flags[i] = 0;
    rh.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
  }
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  rtcIntersect16(valid, impl_->scene, &context, &rh);
  for (int i = 0; i < 16; ++i) {
    RayHit& h = hits[static_cast<size_t>(i)];
    if (i >= count || rh.hit.geomID[i] == RTC_INVALID_GEOMETRY_ID) {
      h = RayHit{};
      continue;
    }
    h.distance = rh.ray.tfar[i];
    h.geometry = static_cast<int>(rh.hit.geomID[i]);
    h.triangle = static_cast<int>(rh.hit.primID[i]);
    h.normal = Eigen::Vector3f(rh.hit.Ng_x[i], rh.hit.Ng_y[i], rh.hit.Ng_z[i]).normalized();
  }
}

PixelBox ProjectedBox(const core::CameraIntrinsics& k, const core::Pose& X_AK,
                      const core::Points3& pts, int margin, int stride) {
  PixelBox box{k.width, k.height, 0, 0};
  const core::Pose X_KA = X_AK.inverse();
  for (Eigen::Index i = 0; i < pts.cols(); i += stride) {
    const Eigen::Vector3d p = X_KA * pts.col(i);
    if (p.z() <= 0) return {0, 0, k.width, k.height};
    const Eigen::Vector2d uv = k.Project(p);
    box.x0 = std::min(box.x0, static_cast<int>(std::floor(uv.x())) - margin);
    box.y0 = std::min(box.y0, static_cast<int>(std::floor(uv.y())) - margin);
    box.x1 = std::max(box.x1, static_cast<int>(std::ceil(uv.x())) + margin + 1);
    box.y1 = std::max(box.y1, static_cast<int>(std::ceil(uv.y())) + margin + 1);
  }
  return {std::max(box.x0, 0), std::max(box.y0, 0), std::min(box.x1, k.width),
          std::min(box.y1, k.height)};
}

void CastPixelBox(const Raycaster& scene, const core::CameraIntrinsics& k, const core::Pose& X_AK,
                  const PixelBox& box, const std::function<void(int, int, const RayHit&)>& hit,
                  int stride) {
  const int s = std::max(1, stride);
  const int w = (box.x1 - box.x0 + s - 1) / s;
  if (w <= 0 || box.y1 <= box.y0) return;
  Eigen::Matrix3Xf o(3, w), d(3, w);
  o.colwise() = X_AK.translation().cast<float>();
  std::vector<RayHit> hits;
  for (int y = box.y0; y < box.y1; y += s) {
    for (int i = 0; i < w; ++i)
      d.col(i) = (X_AK.linear() * k.Ray({box.x0 + i * s, y})).cast<float>();
    scene.Cast(o, d, hits);  // d has z_K = 1, so the hit distance is the depth
    for (int i = 0; i < w; ++i)
      if (hits[static_cast<size_t>(i)].geometry >= 0)
        hit(box.x0 + i * s, y, hits[static_cast<size_t>(i)]);
  }
}

RenderedView RenderView(const Raycaster& scene, const core::CameraIntrinsics& k,
                        const core::Pose& X_CK) {
  RenderedView view;
  RenderView(scene, k, X_CK, view);
  return view;
}

void RenderView(const Raycaster& scene, const core::CameraIntrinsics& k, const core::Pose& X_CK,
                RenderedView& view) {
  const auto reshape = [&k](auto& image) {
    if (image.width != k.width || image.height != k.height)
      image = std::decay_t<decltype(image)>(k.width, k.height);
  };
  reshape(view.depth), reshape(view.labels),
      reshape(view.cos_incidence);  // every pixel is written below
  const Eigen::Matrix3f R = X_CK.linear().cast<float>();
  const Eigen::Vector3f origin = X_CK.translation().cast<float>();
  // 4 x 4 pixel tiles as SIMD packets of 16 coherent rays.
  Eigen::Matrix<float, 3, 16> d;
  std::array<RayHit, 16> hits;
  std::array<std::pair<int, int>, 16> pixel;
  for (int ty = 0; ty < k.height; ty += 4)
    for (int tx = 0; tx < k.width; tx += 4) {
      int n = 0;
      for (int y = ty; y < std::min(ty + 4, k.height); ++y)
        for (int x = tx; x < std::min(tx + 4, k.width); ++x) {
          d.col(n) = R * k.Ray({x, y}).cast<float>();  // z_K = 1: the hit distance is the depth
          pixel[static_cast<size_t>(n++)] = {x, y};
        }
      scene.CastPacket16(origin, d, n, hits);
      for (int i = 0; i < n; ++i) {
        const RayHit& h = hits[static_cast<size_t>(i)];
        const auto [x, y] = pixel[static_cast<size_t>(i)];
        const bool hit = h.geometry >= 0;
        view.depth.at(x, y) = hit ? h.distance : 0.0f;
        view.labels.at(x, y) = h.geometry;
        view.cos_incidence.at(x, y) = hit ? std::abs(h.normal.dot(d.col(i).normalized())) : 0.0f;
      }
    }
}

}  // namespace stablegrasp::geometry
