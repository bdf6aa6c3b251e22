// The convexity-based grouping ("convex"): small surface patches on the pixel grid (SLIC in
// position and normal, each patch one connected surface), joined across convex boundaries and cut
// at concave ones by the criteria of LCCP (Stein et al. 2014): the convexity of two patches'
// normals and centroids, a concavity tolerance, the sanity criterion for junctions where
// convexity is undefined, and a step check.

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "perception/convex_segments.h"
#include "perception/segmenters.h"

namespace stablegrasp::perception::detail {
namespace {

constexpr double kDeg = std::numbers::pi / 180;

/// Points (smoothed depth, cell frame) and unit normals (towards the camera) of the pixels above
/// the plane: the cross product of the central differences `arm` away along the rows and the
/// columns (over pixels above the plane), one-sided where a side is missing or across a depth
/// edge; `has` where a normal was found.
struct PixelGeometry {
  std::vector<Eigen::Vector3f> point, normal;
  std::vector<uint8_t> has;
};

/// The difference along one axis (dx, dy) at pixel (x, y), false when neither side is usable.
bool Tangent(const DepthGrid& g, const Continuity& continuous, const PixelGeometry& geo,
             const std::vector<uint8_t>& usable, int x, int y, int dx, int dy, int arm,
             Eigen::Vector3f* t) {
  const size_t i = g.Index(x, y);
  auto side = [&](int s, size_t* j) {
    for (int r = arm; r >= 1; r = r / 2) {
      const int xx = x + s * dx * r, yy = y + s * dy * r;
      if (xx < 0 || yy < 0 || xx >= g.width || yy >= g.height) continue;
      *j = g.Index(xx, yy);
      if (usable[*j] && continuous(i, *j, r)) return true;
    }
    return false;
  };
  size_t a = i, b = i;
  const bool fa = side(1, &a), fb = side(-1, &b);
  if (!fa && !fb) return false;
  *t = geo.point[fa ? a : i] - geo.point[fb ? b : i];
  return true;
}

PixelGeometry MeasurePixels(const DepthGrid& g, const Continuity& continuous,
                            const std::vector<float>& zs, const Support& support,
                            const core::Pose& X_CK, double arm_m) {
  PixelGeometry geo;
  geo.point.assign(g.size(), Eigen::Vector3f::Zero());
  geo.normal.assign(g.size(), Eigen::Vector3f::Zero());
  geo.has.assign(g.size(), 0);
  const Eigen::Isometry3f X = X_CK.cast<float>();
  for (size_t i = 0; i < g.size(); ++i)
    if (support.above[i]) geo.point[i] = X * (zs[i] * g.rays[i].cast<float>());
  const Eigen::Vector3f camera = X.translation();
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) {
      const size_t i = g.Index(x, y);
      if (!support.above[i]) continue;
      const int arm = std::clamp(static_cast<int>(std::lround(g.focal * arm_m / zs[i])), 1, 8);
      Eigen::Vector3f tu, tv;
      if (!Tangent(g, continuous, geo, support.above, x, y, 1, 0, arm, &tu) ||
          !Tangent(g, continuous, geo, support.above, x, y, 0, 1, arm, &tv))
        continue;
      Eigen::Vector3f n = tu.cross(tv);
      if (n.norm() < 1e-12f) continue;
      n.normalize();
      if (n.dot(camera - geo.point[i]) < 0) n = -n;
      geo.normal[i] = n, geo.has[i] = 1;
    }
  return geo;
}

/// A patch seed (and, once assigned, the patch's mean): position, normal, pixel centre and the
/// metric spacing of seeds at its depth.
struct Seed {
  Eigen::Vector3f c, n;
  float u{0}, v{0};
  float radius{0};
};

/// Seeds on a grid of `step` pixels: in each block with enough points with a normal, the one
/// nearest the block's centre.
std::vector<Seed> PlaceSeeds(const DepthGrid& g, const PixelGeometry& geo, int step) {
  std::vector<Seed> seeds;
  for (int by = 0; by < g.height; by += step)
    for (int bx = 0; bx < g.width; bx += step) {
      const float cx = bx + 0.5f * (step - 1), cy = by + 0.5f * (step - 1);
      int count = 0;
      size_t best = 0;
      float best_d = 1e30f;
      for (int y = by; y < std::min(by + step, g.height); ++y)
        for (int x = bx; x < std::min(bx + step, g.width); ++x) {
          const size_t i = g.Index(x, y);
          if (!geo.has[i]) continue;
          ++count;
          const float d = (x - cx) * (x - cx) + (y - cy) * (y - cy);
          if (d < best_d) best_d = d, best = i;
        }
      if (count * 8 < step * step) continue;
      Seed s;
      s.c = geo.point[best], s.n = geo.normal[best];
      s.u = static_cast<float>(best % static_cast<size_t>(g.width));
      s.v = static_cast<float>(best / static_cast<size_t>(g.width));
      s.radius = static_cast<float>(step * g.z[best] / g.focal);
      seeds.push_back(s);
    }
  return seeds;
}

/// Per pixel with a normal, the block of `step` x `step` pixels it lies in (-1 for none).
std::vector<int> BlockOwners(const DepthGrid& g, const PixelGeometry& geo, int step) {
  std::vector<int> owner(g.size(), -1);
  const int blocks_x = (g.width + step - 1) / step;
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x)
      if (geo.has[g.Index(x, y)]) owner[g.Index(x, y)] = (y / step) * blocks_x + x / step;
  return owner;
}

/// Each seed to the mean of its pixels (position, normal, pixel centre).
void MoveSeeds(const DepthGrid& g, const PixelGeometry& geo, const std::vector<int>& owner,
               std::vector<Seed>& seeds) {
  std::vector<Eigen::Vector4f> sum_c(seeds.size(), Eigen::Vector4f::Zero());
  std::vector<Eigen::Vector3f> sum_n(seeds.size(), Eigen::Vector3f::Zero());
  std::vector<Eigen::Vector2f> sum_uv(seeds.size(), Eigen::Vector2f::Zero());
  const auto W = static_cast<size_t>(g.width);
  for (size_t i = 0; i < g.size(); ++i) {
    if (owner[i] < 0) continue;
    const auto k = static_cast<size_t>(owner[i]);
    sum_c[k] += Eigen::Vector4f(geo.point[i].x(), geo.point[i].y(), geo.point[i].z(), 1);
    sum_n[k] += geo.normal[i];
    sum_uv[k] += Eigen::Vector2f(static_cast<float>(i % W), static_cast<float>(i / W));
  }
  for (size_t k = 0; k < seeds.size(); ++k) {
    if (sum_c[k].w() == 0) continue;
    const float n = sum_c[k].w();
    seeds[k].c = sum_c[k].head<3>() / n;
    seeds[k].n = sum_n[k].normalized();
    seeds[k].u = sum_uv[k].x() / n, seeds[k].v = sum_uv[k].y() / n;
  }
}

/// SLIC over the seeds: each pixel above the plane goes to the seed within `step` pixels (both
/// axes) that is nearest in (distance / seed spacing)^2 + normal_weight |n - n_seed|^2, then each
/// seed moves to its pixels' mean. Per pixel the seed index, -1 for none.
std::vector<int> AssignPixels(const DepthGrid& g, const PixelGeometry& geo, std::vector<Seed>& seeds,
                              int step, const ConvexParams& p) {
  std::vector<int> owner(g.size(), -1);
  std::vector<float> best(g.size());
  const float w = static_cast<float>(p.normal_weight);
  for (int it = 0; it < p.iterations; ++it) {
    std::fill(best.begin(), best.end(), 1e30f);
    for (size_t k = 0; k < seeds.size(); ++k) {
      const Seed& s = seeds[k];
      const float inv_r2 = 1.0f / (s.radius * s.radius);
      const int x0 = std::max(0, static_cast<int>(s.u) - step),
                x1 = std::min(g.width - 1, static_cast<int>(s.u) + step);
      const int y0 = std::max(0, static_cast<int>(s.v) - step),
                y1 = std::min(g.height - 1, static_cast<int>(s.v) + step);
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) {
          const size_t i = g.Index(x, y);
          if (!geo.has[i]) continue;
          const float d = (geo.point[i] - s.c).squaredNorm() * inv_r2 +
                          w * (geo.normal[i] - s.n).squaredNorm();
          if (d < best[i]) best[i] = d, owner[i] = static_cast<int>(k);
        }
    }
    MoveSeeds(g, geo, owner, seeds);
  }
  return owner;
}

/// Pieces under `min_pixels` join the piece they share most border with; compact ids from 0.
std::vector<int> MergeSmallPatches(const DepthGrid& g, const Continuity& continuous,
                                   std::vector<int> label, const std::vector<int>& size,
                                   int min_pixels, int* count) {
  BorderCounter counter(static_cast<int>(size.size()));
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x)
      if (label[g.Index(x, y)] >= 0) AddPixelBorders(g, continuous, x, y, label, counter);
  const Borders border = counter.Finish();
  std::vector<int> into(size.size()), best_count(size.size(), 0);
  for (size_t k = 0; k < size.size(); ++k) into[k] = static_cast<int>(k);
  for (const auto& [ab, n] : border)
    for (const auto& [s, t] : {std::pair{ab.first, ab.second}, std::pair{ab.second, ab.first}})
      if (size[static_cast<size_t>(s)] < min_pixels && size[static_cast<size_t>(t)] >= min_pixels &&
          n > best_count[static_cast<size_t>(s)])
        best_count[static_cast<size_t>(s)] = n, into[static_cast<size_t>(s)] = t;
  std::vector<int> compact(size.size(), -1);
  int n = 0;
  for (int& l : label) {
    if (l < 0) continue;
    int& c = compact[static_cast<size_t>(into[static_cast<size_t>(l)])];
    if (c < 0) c = n++;
    l = c;
  }
  *count = n;
  return label;
}

/// Patches: the connected (continuous) pieces of each seed's pixels off the creases, compact ids
/// from 0; every other pixel above the plane (on a crease, or without a seed or a normal) then
/// joins the piece it is reached from first (breadth first), those reached from none are pieces
/// of their own, and pieces under `min_pixels` join the piece they share most border with. Sets
/// *count.
std::vector<int> ConnectedPatches(const DepthGrid& g, const Continuity& continuous,
                                  const std::vector<uint8_t>& above, const std::vector<int>& owner,
                                  const std::vector<uint8_t>& crease, int min_pixels,
                                  int* count) {
  UnionFind uf(static_cast<int>(g.size()));
  const size_t W = static_cast<size_t>(g.width);
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) {
      const size_t i = g.Index(x, y);
      if (owner[i] < 0 || crease[i]) continue;
      for (const size_t j : {i + 1, i + W})
        if ((j != i + 1 || x + 1 < g.width) && j < g.size() && owner[j] == owner[i] &&
            !crease[j] && continuous(i, j, 1))
          uf.Unite(static_cast<int>(i), static_cast<int>(j));
    }
  std::vector<int> id(g.size(), -1), label(g.size(), -1), size;
  std::vector<size_t> queue;
  for (size_t i = 0; i < g.size(); ++i) {
    if (owner[i] < 0 || crease[i]) continue;
    int& r = id[static_cast<size_t>(uf.Find(static_cast<int>(i)))];
    if (r < 0) r = static_cast<int>(size.size()), size.push_back(0);
    label[i] = r, ++size[static_cast<size_t>(r)], queue.push_back(i);
  }
  SpreadBreadthFirst(g, queue, [&](size_t i, size_t j) {
    if (!above[j] || label[j] >= 0 || !continuous(i, j, 1)) return false;
    label[j] = label[i], ++size[static_cast<size_t>(label[i])];
    return true;
  });
  const size_t reached = size.size();
  size.resize(static_cast<size_t>(
      LabelUnreached(g, continuous, above, label, static_cast<int>(reached))));
  for (size_t i = 0; i < g.size(); ++i)
    if (label[i] >= static_cast<int>(reached)) ++size[static_cast<size_t>(label[i])];
  return MergeSmallPatches(g, continuous, label, size, min_pixels, count);
}

/// Seed spacing in pixels: patch_size at the median depth of the points above the plane.
int SeedStep(const DepthGrid& g, const Support& support, double patch_size) {
  std::vector<float> z;
  for (size_t i = 0; i < g.size(); i += 7)
    if (support.above[i]) z.push_back(g.z[i]);
  if (z.empty()) return 8;
  std::nth_element(z.begin(), z.begin() + static_cast<std::ptrdiff_t>(z.size() / 2), z.end());
  return std::clamp(static_cast<int>(std::lround(g.focal * patch_size / z[z.size() / 2])), 3, 64);
}

/// Each grown crease pixel (set in `crease`, none in `line`) takes the line of the crease pixel it
/// is reached from first (breadth first over crease pixels).
void GrowCreaseLines(const DepthGrid& g, const std::vector<uint8_t>& crease,
                     std::vector<uint8_t>& line) {
  std::vector<size_t> queue;
  for (size_t i = 0; i < g.size(); ++i)
    if (line[i] != kNoCrease) queue.push_back(i);
  SpreadBreadthFirst(g, queue, [&](size_t i, size_t j) {
    if (!crease[j] || line[j] != kNoCrease) return false;
    line[j] = line[i];
    return true;
  });
}

/// Each patch's centre in the image (mean pixel).
std::vector<Eigen::Vector2f> PatchCentres(const DepthGrid& g, const std::vector<int>& patch,
                                          int count) {
  std::vector<Eigen::Vector3f> sum(static_cast<size_t>(count), Eigen::Vector3f::Zero());
  for (size_t i = 0; i < g.size(); ++i)
    if (patch[i] >= 0)
      sum[static_cast<size_t>(patch[i])] +=
          Eigen::Vector3f(static_cast<float>(i % static_cast<size_t>(g.width)),
                          static_cast<float>(i / static_cast<size_t>(g.width)), 1);
  std::vector<Eigen::Vector2f> at(sum.size());
  for (size_t k = 0; k < sum.size(); ++k) at[k] = sum[k].head<2>() / std::max(1.0f, sum[k].z());
  return at;
}

/// The patches' borders (continuous neighbours, diagonals too, and across small gaps), and how
/// many of their pixel pairs lie on a crease that runs between them.
struct PatchBorders {
  /// Pixel pairs: all, on a crease running between the patches, on any crease, judged free of one.
  Borders all, crease, any_crease, smooth;
};
PatchBorders BordersOf(const DepthGrid& g, const Continuity& continuous,
                       const std::vector<int>& patch, const std::vector<uint8_t>& crease,
                       const std::vector<uint8_t>& line, const std::vector<Eigen::Vector2f>& at,
                       const std::vector<uint8_t>& tested, int count, int max_gap_px) {
  static const Eigen::Vector2f kAcross[4] = {{1, 0}, {0, 1}, {0.7071f, 0.7071f}, {0.7071f, -0.7071f}};
  BorderCounter all(count), on_crease(count), any_crease(count), smooth(count);
  // A crease parts patches a and b where it runs between them: the chord across it along the
  // line joining their centres in the image (within 32 degrees).
  auto between = [&](int l, int m, size_t i) {
    const uint8_t k = line[i];
    if (k == kNoCrease) return false;
    const Eigen::Vector2f d = at[static_cast<size_t>(l)] - at[static_cast<size_t>(m)];
    return std::abs(d.dot(kAcross[k])) >= 0.85f * d.norm();
  };
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) {
      if (patch[g.Index(x, y)] < 0) continue;
      ForEachBorder(g, continuous, x, y, patch, [&](int l, int m, size_t i, size_t j) {
        all.Add(l, m);
        if (crease[i] || crease[j]) {
          any_crease.Add(l, m);
          if (between(l, m, crease[i] ? i : j)) on_crease.Add(l, m);
        } else if (tested[i] && tested[j]) {
          smooth.Add(l, m);
        }
      });
      AddGapBorders(g, continuous, max_gap_px, x, y, patch, all);
    }
  return {all.Finish(), on_crease.Finish(), any_crease.Finish(), smooth.Finish()};
}

int CountOf(const Borders& b, const std::pair<int, int>& key) {
  const auto it = b.find(key);
  return it == b.end() ? 0 : it->second;
}

/// How a junction's patches lie: each behind the other's plane (a clear outward fold), and
/// whether one rises in front of the other's plane by more than ambiguous_elevation_deg.
struct Fold {
  bool clearly_convex, ambiguous;
};

Fold FoldOf(const Patch& a, const Patch& b, const ConvexParams& p) {
  const Eigen::Vector3d d = b.centroid - a.centroid;
  const double b_over_a = a.normal.dot(d), a_over_b = -b.normal.dot(d);
  const bool folded = a.normal.dot(b.normal) < std::cos(p.concavity_tolerance_deg * kDeg);
  return {folded && b_over_a < 0 && a_over_b < 0,
          std::max(b_over_a, a_over_b) > std::sin(p.ambiguous_elevation_deg * kDeg) * d.norm()};
}

/// Whether the junction of two patches joins them: not where the pixels' crease test finds a
/// crease along its border (max_crease_share); else where convex (or concave within the
/// tolerance), and, with smooth_concave, where concave but judged smooth along most of its border
/// (a curved surface).
bool Joins(const Patch& a, const Patch& b, const PatchBorders& borders,
           const std::pair<int, int>& key, int n, const ConvexParams& p) {
  const Fold fold = FoldOf(a, b, p);
  const Borders& crease = fold.ambiguous ? borders.any_crease : borders.crease;
  if (!fold.clearly_convex && CountOf(crease, key) > p.max_crease_share * n) return false;
  const Junction j = ClassifyJunction(a, b, p);
  if (j == Junction::kConvex) return true;
  return j == Junction::kConcave && p.smooth_concave &&
         CountOf(borders.smooth, key) >= p.min_smooth_share * n;
}

/// Segments of fewer than min_patches patches join the neighbouring segment they share most
/// border with (smallest first); isolated ones stay.
void MergeSmallSegments(UnionFind& joined, const Borders& border, int count, int min_patches) {
  std::vector<int> id(static_cast<size_t>(count), -1), roots;
  for (int k = 0; k < count; ++k) {
    int& r = id[static_cast<size_t>(joined.Find(k))];
    if (r < 0) r = static_cast<int>(roots.size()), roots.push_back(joined.Find(k));
  }
  std::vector<double> size(roots.size(), 0.0);
  for (int k = 0; k < count; ++k) size[static_cast<size_t>(id[static_cast<size_t>(joined.Find(k))])] += 1;
  BorderCounter counter(static_cast<int>(roots.size()));
  for (const auto& [ab, n] : border) {
    const int a = id[static_cast<size_t>(joined.Find(ab.first))],
              b = id[static_cast<size_t>(joined.Find(ab.second))];
    if (a != b) counter.Add(a, b, n);
  }
  const Borders between = counter.Finish();
  UnionFind merged(static_cast<int>(roots.size()));
  std::vector<uint8_t> isolated(roots.size(), 0);
  MergeSmallGroups(size, between, min_patches, merged, isolated);
  for (size_t s = 0; s < roots.size(); ++s)
    joined.Unite(roots[s], roots[static_cast<size_t>(merged.Find(static_cast<int>(s)))]);
}

/// The patches' junctions: `connected` over every border, `joined` over those that join (Joins).
void GroupPatches(const std::vector<Patch>& patches, const PatchBorders& border,
                  const ConvexParams& cp, UnionFind& joined, UnionFind& connected) {
  for (const auto& [ab, n] : border.all) {
    connected.Unite(ab.first, ab.second);
    if (Joins(patches[static_cast<size_t>(ab.first)], patches[static_cast<size_t>(ab.second)],
              border, ab, n, cp))
      joined.Unite(ab.first, ab.second);
  }
}

}  // namespace

PixelGroups ConvexSegments(const DepthGrid& g, const Continuity& continuous,
                           const Support& support, const SegmentationParams& p,
                           const core::Pose& X_CK, const core::GrayImage* gray,
                           double* crease_noise) {
  const ConvexParams& cp = p.convex;
  const std::vector<float> smoothed = SmoothedDepth(g, continuous);
  const PixelGeometry geo = MeasurePixels(g, continuous, smoothed, support, X_CK, cp.normal_arm);
  const int step = SeedStep(g, support, cp.patch_size);
  std::vector<int> owner;
  if (cp.iterations > 0) {
    std::vector<Seed> seeds = PlaceSeeds(g, geo, step);
    owner = AssignPixels(g, geo, seeds, step, cp);
  } else {
    owner = BlockOwners(g, geo, step);
  }
  int count = 0;
  std::vector<uint8_t> tested, crease_line;
  const std::vector<uint8_t> crease =
      CreaseMask(g, continuous, smoothed, support, p, crease_noise, &tested, &crease_line);
  const std::vector<int> patch =
      ConnectedPatches(g, continuous, support.above, owner, crease, step * step / 8, &count);
  std::vector<Patch> patches = MeasurePatches(geo.point, geo.normal, patch, count);
  for (size_t i = 0; i < patch.size(); ++i)
    if (patch[i] >= 0 && crease[i]) ++patches[static_cast<size_t>(patch[i])].crease_pixels;
  GrowCreaseLines(g, crease, crease_line);
  const PatchBorders border = BordersOf(g, continuous, patch, crease, crease_line,
                                        PatchCentres(g, patch, count), tested, count, p.max_gap_px);
  UnionFind joined(count), connected(count);
  GroupPatches(patches, border, cp, joined, connected);
  MergeSmallSegments(joined, border.all, count, cp.min_patches);
  PixelGroups groups;
  groups.segment.assign(g.size(), -1), groups.cluster.assign(g.size(), -1);
  for (size_t i = 0; i < g.size(); ++i) {
    if (patch[i] < 0) continue;
    groups.segment[i] = joined.Find(patch[i]);
    groups.cluster[i] = connected.Find(patch[i]);
  }
  const EdgeMap edges = ImageEdges(gray, g.width, g.height, cp.image_cuts);
  if (!edges.edge.empty())
    CutAlongImageEdges(g, continuous, edges, crease_line, cp.image_cuts,
                       cp.min_patches * step * step / 2, groups);
  return groups;
}

}  // namespace stablegrasp::perception::detail

namespace stablegrasp::perception {

using detail::kDeg;

/// A patch's second principal spread at least this share of its first, or its normal is its
/// pixels' mean.
constexpr double kMinSpread = 0.1;

std::vector<Patch> MeasurePatches(const std::vector<Eigen::Vector3f>& point,
                                  const std::vector<Eigen::Vector3f>& normal,
                                  const std::vector<int>& label, int count) {
  std::vector<Eigen::Matrix3d> outer(static_cast<size_t>(count), Eigen::Matrix3d::Zero());
  std::vector<Eigen::Vector3d> mean_n(static_cast<size_t>(count), Eigen::Vector3d::Zero());
  std::vector<Patch> patches(static_cast<size_t>(count));
  for (size_t i = 0; i < label.size(); ++i) {
    if (label[i] < 0) continue;
    Patch& q = patches[static_cast<size_t>(label[i])];
    const Eigen::Vector3d p = point[i].cast<double>();
    q.centroid += p, ++q.pixels;
    outer[static_cast<size_t>(label[i])] += p * p.transpose();
    mean_n[static_cast<size_t>(label[i])] += normal[i].cast<double>();
  }
  for (size_t k = 0; k < patches.size(); ++k) {
    Patch& q = patches[k];
    if (q.pixels == 0) continue;
    q.centroid /= q.pixels;
    const Eigen::Vector3d m = mean_n[k].normalized();
    q.normal = m;
    if (q.pixels < 6) continue;
    const Eigen::Matrix3d cov = outer[k] / q.pixels - q.centroid * q.centroid.transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
    eig.computeDirect(cov);
    // A patch drawn out along a line (a strip at an object's edge) fixes no plane about it.
    if (eig.eigenvalues()(1) < kMinSpread * eig.eigenvalues()(2)) continue;
    const Eigen::Vector3d n = eig.eigenvectors().col(0);
    q.normal = n.dot(m) < 0 ? -n : n;
  }
  return patches;
}

Junction ClassifyJunction(const Patch& a, const Patch& b, const ConvexParams& p) {
  const Eigen::Vector3d d = a.centroid - b.centroid;
  const double dist = d.norm();
  if (dist < 1e-9) return Junction::kConvex;
  const double beta = std::acos(std::clamp(a.normal.dot(b.normal), -1.0, 1.0)) / kDeg;
  // A step: one centroid off the other's plane by more than the turn of the normals explains.
  if (p.step_check) {
    const double expected = a.normal.cross(b.normal).norm() * dist;
    const double off = std::min(std::abs(d.dot(a.normal)), std::abs(d.dot(b.normal)));
    if (off > expected + p.step_tolerance) return Junction::kStep;
  }
  // Sanity: convexity is undefined where the patches lie along their planes' intersection.
  if (p.sanity_check && beta > 1e-3) {
    const Eigen::Vector3d s = a.normal.cross(b.normal).normalized();
    const double along = std::acos(std::min(1.0, std::abs(s.dot(d) / dist))) / kDeg;
    const double threshold = 60.0 / (1.0 + std::exp(-0.25 * (beta - 25.0)));
    if (along < threshold) return Junction::kSingular;
  }
  const bool convex = (a.normal - b.normal).dot(d) >= 0;
  return convex || beta < p.concavity_tolerance_deg ? Junction::kConvex : Junction::kConcave;
}

}  // namespace stablegrasp::perception
