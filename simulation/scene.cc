#include "simulation/scene.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>
#include <sstream>

#include "core/error.h"
#include "core/polygon2d.h"
#include "geometry/mass_properties.h"
#include "geometry/primitives.h"
#include "geometry/raycaster.h"

namespace stablegrasp::simulation {

using datasets::BoardTexture;
using datasets::MakeTagGrid;
using datasets::Scene;
using datasets::SceneFrame;
using datasets::SceneObject;
using geometry::CastPixelBox;
using geometry::PixelBox;
using geometry::PlaceOnPlane;
using geometry::PreparedModel;
using geometry::ProjectedBox;
using geometry::Raycaster;
using geometry::RayHit;
using geometry::RenderedView;
using geometry::RenderView;
using geometry::RestingPose;

namespace {


/// Convex footprint (xy) of a posed mesh.
std::vector<Eigen::Vector2d> Footprint(const core::TriangleMesh& mesh, const core::Pose& X_CO) {
  std::vector<Eigen::Vector2d> pts;
  for (Eigen::Index i = 0; i < mesh.vertices.cols(); ++i)
    pts.push_back((X_CO * mesh.vertices.col(i)).head<2>());
  std::vector<Eigen::Vector2d> hull;
  for (int i : core::ConvexHull2D(pts)) hull.push_back(pts[static_cast<size_t>(i)]);
  return hull;
}

/// Separating-axis gap between two convex polygons: > 0 apart, <= 0 overlapping.
double Gap(const std::vector<Eigen::Vector2d>& a, const std::vector<Eigen::Vector2d>& b) {
  double best = -std::numeric_limits<double>::infinity();
  for (const auto* poly : {&a, &b}) {
    const size_t n = poly->size();
    for (size_t i = 0; i < n; ++i) {
      const Eigen::Vector2d e = (*poly)[(i + 1) % n] - (*poly)[i];
      const Eigen::Vector2d axis = Eigen::Vector2d(e.y(), -e.x()).normalized();
      double amin = 1e9, amax = -1e9, bmin = 1e9, bmax = -1e9;
      for (const auto& p : a)
        amin = std::min(amin, axis.dot(p)), amax = std::max(amax, axis.dot(p));
      for (const auto& p : b)
        bmin = std::min(bmin, axis.dot(p)), bmax = std::max(bmax, axis.dot(p));
      best = std::max(best, std::max(bmin - amax, amin - bmax));
    }
  }
  return best;
}

core::Pose LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, double roll) {
  const Eigen::Vector3d z = (target - eye).normalized();
  Eigen::Vector3d x = Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitX().dot(z) * z;
  x = Eigen::AngleAxisd(roll, z) * x.normalized();
  core::Pose X_CK = core::Pose::Identity();
  X_CK.linear() << x, z.cross(x), z;
  X_CK.translation() = eye;
  return X_CK;
}

/// Separable Gaussian blur with clamped borders.
core::Image<float> GaussianBlur(const core::Image<float>& in, double sigma) {
  const int r = std::max(1, static_cast<int>(std::ceil(3 * sigma)));
  std::vector<float> w(static_cast<size_t>(2 * r + 1));
  float total = 0;
  for (int i = -r; i <= r; ++i)
    total += w[static_cast<size_t>(i + r)] =
        static_cast<float>(std::exp(-0.5 * i * i / (sigma * sigma)));
  for (auto& v : w) v /= total;
  core::Image<float> tmp(in.width, in.height), out(in.width, in.height);
  for (int y = 0; y < in.height; ++y)
    for (int x = 0; x < in.width; ++x) {
      float acc = 0;
      for (int i = -r; i <= r; ++i)
        acc += w[static_cast<size_t>(i + r)] * in.at(std::clamp(x + i, 0, in.width - 1), y);
      tmp.at(x, y) = acc;
    }
  for (int y = 0; y < in.height; ++y)
    for (int x = 0; x < in.width; ++x) {
      float acc = 0;
      for (int i = -r; i <= r; ++i)
        acc += w[static_cast<size_t>(i + r)] * tmp.at(x, std::clamp(y + i, 0, in.height - 1));
      out.at(x, y) = acc;
    }
  return out;
}

bool SeesPoint(const core::CameraIntrinsics& k, const core::Pose& X_KC,
               const Eigen::Vector3d& p_C) {
  const Eigen::Vector3d p = X_KC * p_C;
  if (p.z() <= 0.05) return false;
  const Eigen::Vector2d uv = k.Project(p);
  return uv.x() >= 0 && uv.y() >= 0 && uv.x() <= k.width - 1 && uv.y() <= k.height - 1;
}

using Polygon = std::vector<Eigen::Vector2d>;

void ValidateSceneParams(const std::vector<PreparedModel>& models, const SceneParams& p) {
  core::ThrowInputErrorUnless(!models.empty(), "no product models to place");
  core::ThrowInputErrorUnless(
      p.min_objects >= 1 && p.max_objects >= p.min_objects && p.max_objects <= 20,
      "objects per scene must be a range within 1..20");
  core::ThrowInputErrorUnless(p.clutter >= 0 && p.clutter <= 1, "clutter must be in 0..1");
  core::ThrowInputErrorUnless(p.min_height > 0.2 && p.max_height >= p.min_height,
                              "camera heights must be > 0.2 m");
  if (p.pile <= 0) return;
  const double row = p.belt.width / 2 - 0.75 * p.tag_size;
  const geometry::Bin& bin = p.pile_physics.bin;
  std::ostringstream msg;
  msg << "the bin (" << bin.depth + 2 * bin.wall << " m across the belt with its walls) must "
      << "fit between the tag rows (" << 2 * (row - p.tag_size / 2) << " m) and on the belt";
  core::ThrowInputErrorUnless(bin.depth + 2 * bin.wall < 2 * (row - p.tag_size / 2) &&
                                  bin.width + 2 * bin.wall < p.belt.length,
                              msg.str());
}

/// m, the half extents of the region (cell frame, centred) the products' footprints stay in.
struct ProductBand {
  double x_max{0};
  double y_max{0};
};

/// Resting pose by its quasi-static probability.
int DrawRestingPose(const PreparedModel& m, core::Rng& rng) {
  double u = rng.Uniform(), acc = 0;
  int pose = static_cast<int>(m.resting_poses.size()) - 1;
  for (size_t r = 0; r < m.resting_poses.size(); ++r)
    if ((acc += m.resting_poses[r].probability) >= u) {
      pose = static_cast<int>(r);
      break;
    }
  return pose;
}

/// Footprint `fp` (centred on `mid`) moved to centre on `c`.
Polygon Shifted(const Polygon& fp, const Eigen::Vector2d& mid, const Eigen::Vector2d& c) {
  Polygon s = fp;
  for (auto& q : s) q += c - mid;
  return s;
}

/// The smallest Gap of `s` to the placed footprints (infinite when there are none).
double MinGap(const Polygon& s, const std::vector<Polygon>& footprints) {
  double g = std::numeric_limits<double>::infinity();
  for (const auto& f : footprints) g = std::min(g, Gap(s, f));
  return g;
}

/// Slide from `at` towards a random placed product until the footprints (nearly) touch; nothing
/// when the footprint overlaps one at `at` already.
std::optional<Eigen::Vector2d> SlideToTouch(const Polygon& fp, const Eigen::Vector2d& mid,
                                            Eigen::Vector2d at,
                                            const std::vector<Polygon>& footprints,
                                            core::Rng& rng) {
  const auto& target =
      footprints[static_cast<size_t>(rng.Index(static_cast<int>(footprints.size())))];
  Eigen::Vector2d goal = Eigen::Vector2d::Zero();
  for (const auto& q : target) goal += q / static_cast<double>(target.size());
  if (MinGap(Shifted(fp, mid, at), footprints) <= 0) return std::nullopt;
  double lo_t = 0, hi_t = 1;  // fraction of the way from `at` to `goal`
  for (int it = 0; it < 30; ++it) {
    const double mid_t = 0.5 * (lo_t + hi_t);
    (MinGap(Shifted(fp, mid, at + mid_t * (goal - at)), footprints) > 0.0002 ? lo_t : hi_t) = mid_t;
  }
  at += lo_t * (goal - at);
  return at;
}

/// One attempt to place a random product in a random resting pose and yaw at a random place of
/// `band` (pushed against a placed one with probability p.clutter); on success it joins
/// `objects` and its footprint `footprints`.
bool TryPlaceProduct(const std::vector<PreparedModel>& models, const SceneParams& p,
                     const ProductBand& band, std::vector<Polygon>& footprints,
                     std::vector<SceneObject>& objects, core::Rng& rng) {
  const double x_max = band.x_max, y_max = band.y_max;
  SceneObject obj;
  obj.model = rng.Index(static_cast<int>(models.size()));
  const PreparedModel& m = models[static_cast<size_t>(obj.model)];
  obj.resting_pose = DrawRestingPose(m, rng);
  const RestingPose& rest = m.resting_poses[static_cast<size_t>(obj.resting_pose)];
  const double yaw = rng.Uniform(-std::numbers::pi, std::numbers::pi);
  obj.X_CO = PlaceOnPlane(rest, 0, 0, yaw);
  // Centre the footprint on the sampled position.
  std::vector<Eigen::Vector2d> fp = Footprint(m.model.mesh, obj.X_CO);
  Eigen::Vector2d lo = fp.front(), hi = fp.front();
  for (const auto& q : fp) lo = lo.cwiseMin(q), hi = hi.cwiseMax(q);
  const Eigen::Vector2d half = 0.5 * (hi - lo), mid = 0.5 * (hi + lo);
  if (half.x() > x_max || half.y() > y_max) return false;
  // y before x, as GCC evaluated the constructor's arguments when this was one expression (an
  // order C++ leaves open), so the scenes stay as they were.
  const double at_y = rng.Uniform(-y_max + half.y(), y_max - half.y());
  Eigen::Vector2d at(rng.Uniform(-x_max + half.x(), x_max - half.x()), at_y);
  const bool touch = !footprints.empty() && rng.Uniform() < p.clutter;
  if (touch) {
    const std::optional<Eigen::Vector2d> slid = SlideToTouch(fp, mid, at, footprints, rng);
    if (!slid) return false;
    at = *slid;
  }
  const auto s = Shifted(fp, mid, at);
  const double gap = MinGap(s, footprints);
  if (gap <= (touch ? 0.0 : p.min_gap)) return false;
  bool inside = true;
  for (const auto& q : s) inside = inside && std::abs(q.x()) <= x_max && std::abs(q.y()) <= y_max;
  if (!inside) return false;
  obj.X_CO.translation().head<2>() += at - mid;
  footprints.push_back(s);
  objects.push_back(obj);
  return true;
}

/// A random number of products (min_objects .. max_objects), each placed in at most max_tries
/// attempts. @throws core::InputError when one cannot be placed.
std::vector<SceneObject> PlaceProducts(const std::vector<PreparedModel>& models,
                                       const SceneParams& p, const ProductBand& band,
                                       core::Rng& rng) {
  const int count = p.min_objects + rng.Index(p.max_objects - p.min_objects + 1);
  std::vector<SceneObject> objects;
  std::vector<Polygon> footprints;
  for (int n = 0; n < count; ++n) {
    bool placed = false;
    for (int attempt = 0; attempt < p.max_tries && !placed; ++attempt)
      placed = TryPlaceProduct(models, p, band, footprints, objects, rng);
    if (!placed) {
      std::ostringstream msg;
      msg << "cannot place product " << n + 1 << " of " << count << " on the belt after "
          << p.max_tries << " tries: use fewer --objects or a lower --clutter";
      throw core::InputError(msg.str());
    }
  }
  return objects;
}

/// Camera: height, tilt and azimuth from the ranges; it must see the product band and the belt
/// (the tag rows at +-`row`). @throws core::InputError when 50 draws never do.
core::Pose DrawCamera(const core::CameraIntrinsics& camera, const SceneParams& p, double x_max,
                      double row, core::Rng& rng) {
  for (int attempt = 0; attempt < 50; ++attempt) {
    const double h = rng.Uniform(p.min_height, p.max_height);
    const double tilt = rng.Uniform(0, p.max_tilt_deg) * std::numbers::pi / 180;
    const double azimuth = rng.Uniform(-std::numbers::pi, std::numbers::pi);
    const double target_y = rng.Uniform(-0.02, 0.02);  // (likewise)
    const Eigen::Vector3d target(rng.Uniform(-0.02, 0.02), target_y, 0);
    const Eigen::Vector3d eye = target + h * Eigen::Vector3d(std::tan(tilt) * std::cos(azimuth),
                                                             std::tan(tilt) * std::sin(azimuth), 1);
    const core::Pose X_CK = LookAt(eye, target, rng.Uniform(-0.1, 0.1));
    const core::Pose X_KC = X_CK.inverse();
    bool sees = true;
    for (const double sx : {-1.0, 1.0})
      for (const double sy : {-1.0, 1.0})
        sees = sees && SeesPoint(camera, X_KC, {sx * x_max, sy * (row + p.tag_size / 2), 0});
    if (!sees) continue;
    return X_CK;
  }
  throw core::InputError(
      "no camera pose in the given height/tilt ranges sees the belt and the tag rows: lower the "
      "camera tilt or raise its height");
}

/// Objects alone: full-silhouette pixel counts and boxes (for visible fractions).
void MeasureSilhouettes(const Scene& scene, const std::vector<PreparedModel>& models,
                        SceneFrame& frame) {
  const core::CameraIntrinsics& k = scene.camera;
  for (const auto& o : scene.objects) {
    Raycaster alone;
    alone.Add(models[static_cast<size_t>(o.model)].model.mesh, o.X_CO);
    alone.Commit();
    // Only the box of the projected vertices (plus a margin for distortion) can be hit.
    const PixelBox box = ProjectedBox(
        k, scene.X_CK, o.X_CO * models[static_cast<size_t>(o.model)].model.mesh.vertices, 3);
    int count = 0, x0 = k.width, y0 = k.height, x1 = -1, y1 = -1;
    CastPixelBox(alone, k, scene.X_CK, box, [&](int x, int y, const RayHit&) {
      ++count, x0 = std::min(x0, x), y0 = std::min(y0, y), x1 = std::max(x1, x),
               y1 = std::max(y1, y);
    });
    frame.px_count_all.push_back(count);
    frame.bbox_obj.push_back(count > 0 ? std::array<int, 4>{x0, y0, x1 - x0 + 1, y1 - y0 + 1}
                                       : std::array<int, 4>{-1, -1, 0, 0});
  }
}

/// Grey image: 2 x 2 supersampling, Lambertian shading, the tag board on the belt; the light's
/// gradient drawn from `rng`. Radiance on the 0..255 scale. Geometries below `supports` are the
/// belt's and the bin's (BeltMeshes).
core::Image<float> RenderRadiance(const Raycaster& caster, const Scene& scene, int supports,
                                  core::Rng& rng) {
  const core::CameraIntrinsics& k = scene.camera;
  const BoardTexture texture(scene.board);
  const Eigen::Vector3f light = Eigen::Vector3f(0.3f, 0.2f, 1.0f).normalized();
  const Eigen::Matrix3f R = scene.X_CK.linear().cast<float>();
  const Eigen::Vector3f eye = scene.X_CK.translation().cast<float>();
  const double gx = rng.Uniform(-1, 1), gy = rng.Uniform(-1, 1);  // direction of the light gradient
  core::Image<float> radiance(k.width, k.height, 0.0f);
  const float offsets[4][2] = {{-0.25f, -0.25f}, {0.25f, -0.25f}, {-0.25f, 0.25f}, {0.25f, 0.25f}};
  Eigen::Matrix3Xf o(3, 4 * k.width), d(3, 4 * k.width);
  o.colwise() = eye;
  std::vector<RayHit> hits;
  for (int y = 0; y < k.height; ++y) {
    for (int x = 0; x < k.width; ++x)
      for (int s = 0; s < 4; ++s)
        d.col(4 * x + s) = R * k.Ray({x + offsets[s][0], y + offsets[s][1]}).cast<float>();
    caster.Cast(o, d, hits);
    for (int x = 0; x < k.width; ++x) {
      double sum = 0;
      for (int s = 0; s < 4; ++s) {
        const RayHit& h = hits[static_cast<size_t>(4 * x + s)];
        if (h.geometry < 0) continue;
        float albedo = h.geometry == 0                ? 0.25f
                       : h.geometry == 1              ? 0.42f
                       : h.geometry < supports ? 0.6f
                                                      : 0.78f;
        if (h.geometry == 1) {
          const Eigen::Vector3f p = eye + h.distance * d.col(4 * x + s);
          const float t = texture.Sample(p.cast<double>());
          if (t >= 0) albedo = 0.06f + 0.86f * t;
        }
        Eigen::Vector3f n = h.normal;
        if (n.dot(d.col(4 * x + s)) > 0) n = -n;  // facing the camera
        sum += albedo * (0.45f + 0.55f * std::max(0.0f, n.dot(light)));
      }
      const double u = (x - k.cx) / k.width, v = (y - k.cy) / k.height;
      const double illumination = (1.0 - 0.35 * (u * u + v * v)) * (1.0 + 0.15 * (gx * u + gy * v));
      radiance.at(x, y) = static_cast<float>(255.0 * illumination * sum / 4);
    }
  }
  return radiance;
}

/// The grey image from the radiance: optical blur (sigma gray_blur_px, none when 0), sensor
/// noise (sigma gray_noise) drawn from `rng`, rounded and clamped to 0..255.
core::GrayImage ToGray(core::Image<float> radiance, double gray_blur_px, double gray_noise,
                       core::Rng& rng) {
  if (gray_blur_px > 0) radiance = GaussianBlur(radiance, gray_blur_px);
  core::GrayImage gray(radiance.width, radiance.height);
  for (size_t i = 0; i < radiance.data.size(); ++i)
    gray.data[i] = static_cast<uint8_t>(
        std::clamp(std::lround(radiance.data[i] + gray_noise * rng.Normal()), 0L, 255L));
  return gray;
}

}  // namespace

std::vector<PreparedModel> PrepareCatalogue(const std::string& set) {
  std::vector<PreparedModel> models;
  for (auto& m : ProductCatalogue(set)) models.push_back(PrepareModel(std::move(m)));
  return models;
}

Scene ComposeScene(const std::vector<PreparedModel>& models, const SceneParams& p, core::Rng& rng) {
  ValidateSceneParams(models, p);
  Scene scene;
  scene.belt = p.belt;
  scene.camera = core::CameraIntrinsics::Preset(p.camera);
  if (p.distortion) scene.camera.distortion = {-0.05, 0.01, 0.0005, -0.0005, 0.0};
  const double row = p.belt.width / 2 - 0.75 * p.tag_size;
  scene.board = MakeTagGrid(2, 4, p.tag_size, 0.14, 2 * row);

  // Products: inside the band between the tag rows, within the central part of the belt; or
  // a pile in a bin there.
  const double y_max = row - 0.75 * p.tag_size;
  double x_max = 0.16;
  if (p.pile > 0) {
    PileParams pile = p.pile_physics;
    pile.objects = p.pile;
    scene.belt.bin = pile.bin;
    scene.objects = DropPile(models, pile, rng);
    x_max = std::max(x_max, pile.bin.width / 2 + pile.bin.wall);
  } else {
    scene.objects = PlaceProducts(models, p, ProductBand{x_max, y_max}, rng);
  }
  scene.X_CK = DrawCamera(scene.camera, p, x_max, row, rng);
  return scene;
}

SceneFrame RenderScene(const Scene& scene, const std::vector<PreparedModel>& models,
                       const DepthNoiseParams& noise, core::Rng& rng, double gray_blur_px,
                       double gray_noise) {
  const core::CameraIntrinsics& k = scene.camera;
  Raycaster caster;
  const std::vector<core::TriangleMesh> support = BeltMeshes(scene.belt);
  const int supports = static_cast<int>(support.size());
  for (const auto& m : support) caster.Add(m, core::Pose::Identity());
  for (const auto& o : scene.objects)
    caster.Add(models[static_cast<size_t>(o.model)].model.mesh, o.X_CO);
  caster.Commit();

  SceneFrame frame;
  const RenderedView view = RenderView(caster, k, scene.X_CK);
  frame.depth_true = view.depth;
  frame.labels = core::LabelImage(k.width, k.height, -1);
  for (size_t i = 0; i < view.labels.data.size(); ++i)
    if (view.labels.data[i] >= supports) frame.labels.data[i] = view.labels.data[i] - supports;
  frame.depth = ApplyDepthNoise(view, k, noise, rng);
  MeasureSilhouettes(scene, models, frame);
  frame.gray = ToGray(RenderRadiance(caster, scene, supports, rng), gray_blur_px, gray_noise, rng);
  return frame;
}

}  // namespace stablegrasp::simulation
