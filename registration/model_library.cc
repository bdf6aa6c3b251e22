#include "registration/model_library.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>
#include <cmath>
#include <limits>
#include <numbers>

#include "geometry/surface_nodes.h"

namespace stablegrasp::registration {

NearestGrid::NearestGrid(const core::Points3& points, double max_distance, double voxel)
    : points_(points) {
  if (points.cols() == 0) return;
  const Eigen::Vector3d lo = points.rowwise().minCoeff().array() - max_distance;
  const Eigen::Vector3d hi = points.rowwise().maxCoeff().array() + max_distance;
  voxel_ = std::max(voxel, (hi - lo).maxCoeff() / 1000);
  origin_ = lo;
  nx_ = static_cast<int64_t>(std::ceil((hi.x() - lo.x()) / voxel_)) + 1;
  ny_ = static_cast<int64_t>(std::ceil((hi.y() - lo.y()) / voxel_)) + 1;
  nz_ = static_cast<int64_t>(std::ceil((hi.z() - lo.z()) / voxel_)) + 1;
  nearest_.assign(static_cast<size_t>(nx_ * ny_ * nz_), -1);
  std::vector<float> best(nearest_.size(), std::numeric_limits<float>::infinity());
  // Every point claims the voxels whose centres lie within max_distance + half a diagonal of it,
  // so that a query within max_distance of its nearest point finds a claimed voxel.
  const double reach = max_distance + 0.5 * std::sqrt(3.0) * voxel_;
  const int r = static_cast<int>(std::ceil(reach / voxel_));
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    const Eigen::Vector3d g = (points.col(i) - origin_) / voxel_;
    const int64_t cx = static_cast<int64_t>(g.x()), cy = static_cast<int64_t>(g.y()),
                  cz = static_cast<int64_t>(g.z());
    for (int64_t z = std::max<int64_t>(0, cz - r); z <= std::min(nz_ - 1, cz + r); ++z)
      for (int64_t y = std::max<int64_t>(0, cy - r); y <= std::min(ny_ - 1, cy + r); ++y)
        for (int64_t x = std::max<int64_t>(0, cx - r); x <= std::min(nx_ - 1, cx + r); ++x) {
          const Eigen::Vector3d centre =
              origin_ + voxel_ * Eigen::Vector3d(x + 0.5, y + 0.5, z + 0.5);
          const float d = static_cast<float>((centre - points.col(i)).norm());
          const size_t k = static_cast<size_t>((z * ny_ + y) * nx_ + x);
          if (d <= reach && d < best[k]) best[k] = d, nearest_[k] = static_cast<int32_t>(i);
        }
  }
}

Eigen::Vector2d TopViewSize(const Eigen::Matrix2Xd& xy, double trim) {
  const Eigen::Index n = xy.cols();
  if (n == 0) return Eigen::Vector2d::Zero();
  std::vector<double> proj(static_cast<size_t>(n));
  const size_t lo = static_cast<size_t>(trim * static_cast<double>(n - 1));
  const size_t hi = static_cast<size_t>((1 - trim) * static_cast<double>(n - 1));
  double longest = 0, shortest = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 18; ++k) {
    const double a = k * std::numbers::pi / 18;
    const Eigen::Vector2d d(std::cos(a), std::sin(a));
    for (Eigen::Index i = 0; i < n; ++i) proj[static_cast<size_t>(i)] = d.dot(xy.col(i));
    double extent;
    if (trim > 0) {
      std::nth_element(proj.begin(), proj.begin() + static_cast<long>(lo), proj.end());
      const double low = proj[lo];
      std::nth_element(proj.begin(), proj.begin() + static_cast<long>(hi), proj.end());
      extent = proj[hi] - low;
    } else {
      const auto [mn, mx] = std::minmax_element(proj.begin(), proj.end());
      extent = *mx - *mn;
    }
    longest = std::max(longest, extent), shortest = std::min(shortest, extent);
  }
  return {longest, shortest};
}

namespace {

/// The model's RestView of every resting pose (from its samples; cheap, so not cached).
void ComputeRestViews(LibraryModel& m) {
  const core::Points3& P = m.samples.positions;
  m.rest_views.clear();
  std::vector<double> tops;
  for (const geometry::RestingPose& rest : m.resting_poses)
    tops.push_back((rest.R_CO * P).row(2).maxCoeff() + rest.height);
  // Segmentation keeps at most half the thinnest rest's height off the belt (ForParts).
  const double thinnest = tops.empty() ? std::numeric_limits<double>::infinity()
                                       : *std::min_element(tops.begin(), tops.end());
  const double seen_min_height = std::min(kSeenMinHeight, 0.5 * thinnest);
  for (size_t r = 0; r < m.resting_poses.size(); ++r) {
    const geometry::RestingPose& rest = m.resting_poses[r];
    const core::Pose X0 = geometry::PlaceOnPlane(rest, 0, 0, 0);
    RestView v;
    v.top = tops[r];
    Eigen::Matrix2Xd footprint(2, (P.cols() + 2) / 3);
    v.seen_points.resize(3, footprint.cols()), v.seen_normals.resize(3, footprint.cols());
    int all = 0, seen = 0;
    for (Eigen::Index i = 0; i < P.cols(); i += 3) {
      const Eigen::Vector3d q = X0 * P.col(i);
      footprint.col(all++) = q.head<2>();
      if (q.z() < seen_min_height) continue;
      v.seen_points.col(seen) = q, v.seen_normals.col(seen) = X0.linear() * m.samples.normals.col(i);
      ++seen;
    }
    v.size = TopViewSize(footprint.leftCols(all));
    v.seen_points.conservativeResize(3, seen), v.seen_normals.conservativeResize(3, seen);
    m.rest_views.push_back(std::move(v));
  }
}

template <typename T>
void Put(std::ostream& out, const T& v) {
  out.write(reinterpret_cast<const char*>(&v), sizeof(T));
}
template <typename T>
bool Get(std::istream& in, T& v) {
  return static_cast<bool>(in.read(reinterpret_cast<char*>(&v), sizeof(T)));
}
/// A fixed-row, dynamic-column Eigen matrix (points, normals, features).
template <typename M>
void PutMatrix(std::ostream& out, const M& m) {
  Put(out, static_cast<int64_t>(m.cols()));
  out.write(reinterpret_cast<const char*>(m.data()),
            static_cast<std::streamsize>(sizeof(typename M::Scalar) * m.size()));
}
template <typename M>
bool GetMatrix(std::istream& in, M& m) {
  int64_t cols = 0;
  if (!Get(in, cols) || cols < 0 || cols > 100'000'000) return false;
  m.resize(M::RowsAtCompileTime, cols);
  return static_cast<bool>(in.read(reinterpret_cast<char*>(m.data()),
                                   static_cast<std::streamsize>(sizeof(typename M::Scalar) * m.size())));
}
bool GetFeatures(std::istream& in, PointFeatures& f) {
  return GetMatrix(in, f.points) && GetMatrix(in, f.normals) && GetMatrix(in, f.fpfh) &&
         f.normals.cols() == f.points.cols() && f.fpfh.cols() == f.points.cols();
}
void PutFeatures(std::ostream& out, const PointFeatures& f) {
  PutMatrix(out, f.points), PutMatrix(out, f.normals), PutMatrix(out, f.fpfh);
}

/// FNV-1a over bytes.
struct Hash {
  uint64_t h{1469598103934665603ull};
  void Add(const void* data, size_t n) {
    const auto* b = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
  }
  template <typename T>
  void Add(const T& v) {
    Add(&v, sizeof(T));
  }
};

constexpr uint32_t kCacheMagic = 0x53474c42;  // "SGLB"
// 2: FPFH features; 3: the key in the file; 4: features scaled with the part's size
constexpr uint32_t kCacheVersion = 4;
/// m: features of parts larger than this (bounding-box diagonal) use voxels and radii scaled up.
constexpr double kFeatureReferenceSize = 0.1;
constexpr double kGridDistance = 0.006;  // m, the farthest query (point removal, 1.5 x 4 mm)

}  // namespace

void NearestGrid::Write(std::ostream& out) const {
  PutMatrix(out, points_);
  Put(out, origin_), Put(out, voxel_), Put(out, nx_), Put(out, ny_), Put(out, nz_);
  // Run-length coded: most voxels are empty (-1).
  std::vector<std::pair<int32_t, uint32_t>> runs;
  for (const int32_t v : nearest_) {
    if (!runs.empty() && runs.back().first == v && runs.back().second < UINT32_MAX)
      ++runs.back().second;
    else
      runs.emplace_back(v, 1);
  }
  Put(out, static_cast<uint64_t>(runs.size()));
  for (const auto& [v, n] : runs) Put(out, v), Put(out, n);
}

bool NearestGrid::Read(std::istream& in) {
  if (!GetMatrix(in, points_)) return false;
  if (!Get(in, origin_) || !Get(in, voxel_) || !Get(in, nx_) || !Get(in, ny_) || !Get(in, nz_))
    return false;
  if (!origin_.allFinite() || !std::isfinite(voxel_) || voxel_ <= 0 || nx_ < 0 || ny_ < 0 ||
      nz_ < 0 || nx_ > 4096 || ny_ > 4096 || nz_ > 4096 || nx_ * ny_ * nz_ > 2'000'000'000)
    return false;
  uint64_t count = 0;
  if (!Get(in, count)) return false;
  nearest_.clear();
  nearest_.reserve(static_cast<size_t>(nx_ * ny_ * nz_));
  for (uint64_t r = 0; r < count; ++r) {
    int32_t v = 0;
    uint32_t n = 0;
    if (!Get(in, v) || !Get(in, n) || v < -1 || v >= points_.cols() ||
        nearest_.size() + n > static_cast<size_t>(nx_ * ny_ * nz_))
      return false;
    nearest_.insert(nearest_.end(), n, v);
  }
  return nearest_.size() == static_cast<size_t>(nx_ * ny_ * nz_);
}

ModelLibrary::ModelLibrary(const std::vector<geometry::PreparedModel>& models, double spacing,
                           const std::vector<int>& obj_ids, const std::string& cache_dir) {
  models_.resize(models.size());
  for (size_t i = 0; i < models.size(); ++i)
    point_pairs_.push_back(std::make_unique<PointPairSlot>());
  Hash key;
  const FeatureParams features;  // the library's features, for the fallback alignment
  key.Add(kCacheVersion), key.Add(spacing), key.Add(kGridDistance);
  key.Add(features.voxel), key.Add(features.feature_radius);
  for (size_t i = 0; i < models.size(); ++i) {
    LibraryModel& m = models_[i];
    m.obj_id = i < obj_ids.size() ? obj_ids[i] : static_cast<int>(i) + 1;
    m.name = models[i].model.name;
    m.resting_poses = models[i].resting_poses;
    const auto& mesh = models[i].model.mesh;
    m.diameter = (mesh.vertices.rowwise().maxCoeff() - mesh.vertices.rowwise().minCoeff()).norm();
    const double scale = std::max(1.0, m.diameter / kFeatureReferenceSize);
    m.feature_params = {features.voxel * scale, features.feature_radius * scale};
    m.caster = std::make_unique<geometry::Raycaster>();
    m.caster->Add(mesh, core::Pose::Identity());
    m.caster->Commit();
    key.Add(mesh.vertices.data(), sizeof(double) * static_cast<size_t>(mesh.vertices.size()));
    key.Add(mesh.faces.data(), sizeof(int) * static_cast<size_t>(mesh.faces.size()));
  }
  if (!cache_dir.empty()) {
    char name[64];
    std::snprintf(name, sizeof(name), "library-%016llx.bin",
                  static_cast<unsigned long long>(key.h));
    cache_file_ = (std::filesystem::path(cache_dir) / name).string();
    std::ifstream in(cache_file_, std::ios::binary);
    uint32_t magic = 0, version = 0;
    uint64_t stored_key = 0, count = 0;
    // The key is in the file as well as its name: a file copied or renamed from another
    // library (other models, other parameters) is not this one's.
    bool ok = in && Get(in, magic) && Get(in, version) && Get(in, stored_key) && Get(in, count) &&
              magic == kCacheMagic && version == kCacheVersion && stored_key == key.h &&
              count == models_.size();
    for (size_t i = 0; ok && i < models_.size(); ++i)
      ok = GetMatrix(in, models_[i].samples.positions) &&
           GetMatrix(in, models_[i].samples.normals) &&
           models_[i].samples.normals.cols() == models_[i].samples.positions.cols() &&
           models_[i].grid.Read(in) && GetFeatures(in, models_[i].features);
    if (ok) {
      for (LibraryModel& m : models_) ComputeRestViews(m);
      from_cache_ = true;
      return;
    }
  }
  for (size_t i = 0; i < models.size(); ++i) {
    geometry::NodeParams p;
    p.spacing = spacing;
    models_[i].samples = geometry::SampleSurfaceNodes(models[i].model.mesh, p);
    models_[i].grid = NearestGrid(models_[i].samples.positions, kGridDistance);
    models_[i].features = ComputeFeatures(models_[i].samples.positions,
                                          models_[i].samples.normals, models_[i].feature_params);
    ComputeRestViews(models_[i]);
  }
  if (cache_file_.empty()) return;
  // Written beside, then renamed: a reader never sees half a file.
  std::error_code error;
  std::filesystem::create_directories(cache_dir, error);
  const std::string partial = cache_file_ + "." + std::to_string(getpid()) + ".partial";
  {
    std::ofstream out(partial, std::ios::binary);
    Put(out, kCacheMagic), Put(out, kCacheVersion), Put(out, key.h);
    Put(out, static_cast<uint64_t>(models_.size()));
    for (const LibraryModel& m : models_) {
      PutMatrix(out, m.samples.positions);
      PutMatrix(out, m.samples.normals);
      m.grid.Write(out);
      PutFeatures(out, m.features);
    }
    out.close();  // errors at close (a full disk) count too
    if (!out) {
      std::filesystem::remove(partial, error);
      std::fprintf(stderr, "warning: cannot write the model cache '%s'\n", cache_file_.c_str());
      return;
    }
  }
  std::filesystem::rename(partial, cache_file_, error);
  if (error) {
    std::filesystem::remove(partial, error);
    std::fprintf(stderr, "warning: cannot write the model cache '%s'\n", cache_file_.c_str());
  }
}

const PpfModel& ModelLibrary::point_pairs(int i) const {
  PointPairSlot& slot = *point_pairs_.at(static_cast<size_t>(i));
  std::call_once(slot.trained, [&] {
    slot.model = std::make_unique<PpfModel>(model(i).samples, model(i).diameter);
  });
  return *slot.model;
}

perception::PartSizes SizesOf(const ModelLibrary& library) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  perception::PartSizes sizes{kInf, kInf, kInf, 0};
  for (int i = 0; i < library.size(); ++i) {
    const LibraryModel& m = library.model(i);
    for (const RestView& v : m.rest_views) {
      sizes.thinnest = std::min(sizes.thinnest, v.top);
      sizes.narrowest = std::min(sizes.narrowest, v.size.y());
    }
    const core::Points3& s = m.samples.positions;
    Eigen::Vector3d e = s.rowwise().maxCoeff() - s.rowwise().minCoeff();
    std::sort(e.data(), e.data() + 3);
    sizes.smallest_face = std::min(sizes.smallest_face, e[0] * e[1]);
    sizes.largest = std::max(sizes.largest, m.diameter);
  }
  for (double* v : {&sizes.thinnest, &sizes.narrowest, &sizes.smallest_face})
    if (!std::isfinite(*v)) *v = 0;
  return sizes;
}

}  // namespace stablegrasp::registration
