#include "datasets/raycaster.h"

#include <embree3/rtcore.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace stablegrasp::datasets {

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
  auto* v = static_cast<float*>(
      rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), nv));
  auto* f = static_cast<unsigned*>(
      rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), nf));
  for (size_t i = 0; i < nv; ++i) {
    const Eigen::Vector3d p = X_CO * mesh.vertices.col(static_cast<Eigen::Index>(i));
    for (int k = 0; k < 3; ++k) v[3 * i + static_cast<size_t>(k)] = static_cast<float>(p[k]);
  }
  for (size_t i = 0; i < nf; ++i)
    for (int k = 0; k < 3; ++k) f[3 * i + static_cast<size_t>(k)] = static_cast<unsigned>(mesh.faces(k, static_cast<Eigen::Index>(i)));
  rtcCommitGeometry(geom);
  rtcAttachGeometryByID(impl_->scene, geom, static_cast<unsigned>(impl_->count));
  rtcReleaseGeometry(geom);
  return impl_->count++;
}

void Raycaster::Commit() { rtcCommitScene(impl_->scene); }

void Raycaster::Cast(const Eigen::Matrix3Xf& o, const Eigen::Matrix3Xf& d, std::vector<RayHit>& hits, float tnear) const {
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
      rh.ray.tfar = std::numeric_limits<float>::infinity();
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

RenderedView RenderView(const Raycaster& scene, const core::CameraIntrinsics& k, const core::Pose& X_CK) {
  RenderedView view;
  view.depth = core::DepthImage(k.width, k.height, 0.0f);
  view.labels = core::LabelImage(k.width, k.height, -1);
  view.cos_incidence = core::Image<float>(k.width, k.height, 0.0f);
  const Eigen::Matrix3f R = X_CK.linear().cast<float>();
  const Eigen::Vector3f origin = X_CK.translation().cast<float>();
  // One image row per batch: coherent, and small enough to stay in cache.
  Eigen::Matrix3Xf o(3, k.width), d(3, k.width);
  o.colwise() = origin;
  std::vector<RayHit> hits;
  for (int y = 0; y < k.height; ++y) {
    for (int x = 0; x < k.width; ++x) d.col(x) = R * k.Ray({x, y}).cast<float>();  // z_K = 1: distance is depth
    scene.Cast(o, d, hits);
    for (int x = 0; x < k.width; ++x) {
      const RayHit& h = hits[static_cast<size_t>(x)];
      if (h.geometry < 0) continue;
      view.depth.at(x, y) = h.distance;
      view.labels.at(x, y) = h.geometry;
      view.cos_incidence.at(x, y) = std::abs(h.normal.dot(d.col(x).normalized()));
    }
  }
  return view;
}

}  // namespace stablegrasp::datasets
