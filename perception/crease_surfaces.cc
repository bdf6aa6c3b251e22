// Surfaces on the pixel grid cut at depth edges and at concave creases found pixel by pixel (the
// "crease" segmenter), and EmitClusters, which every segmenter ends with.

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "perception/segmenters.h"

namespace stablegrasp::perception::detail {
namespace {

/// Concave creases: the smoothed depth behind the chord (in inverse depth, linear on a plane)
/// between two points crease_arm away, in any of four directions.
class CreaseTest {
 public:
  CreaseTest(const DepthGrid& g, const Continuity& c, const std::vector<float>& smoothed,
             const SegmentationParams& p)
      : g_(g), continuous_(c), p_(p), zs_(smoothed) {}

  /// The largest excess of the four directions, less noise_scale x crease_ratio x the arm, in
  /// `excess`; false when no direction could be tested. With `ends`, only the directions whose
  /// two ends are set in it count.
  bool Concavity(size_t i, double noise_scale, double* excess,
                 const std::vector<uint8_t>* ends = nullptr, int* direction = nullptr) const;
  float smoothed(size_t i) const { return zs_[i]; }

 private:
  const DepthGrid& g_;
  const Continuity& continuous_;
  const SegmentationParams& p_;
  const std::vector<float>& zs_;
};

bool CreaseTest::Concavity(size_t i, double noise_scale, double* excess,
                           const std::vector<uint8_t>* ends, int* direction) const {
  static constexpr int kDirs[4][2] = {{1, 0}, {0, 1}, {1, 1}, {1, -1}};
  const int W = g_.width, H = g_.height;
  const double f = g_.focal;
  const int x = static_cast<int>(i % static_cast<size_t>(W)),
            y = static_cast<int>(i / static_cast<size_t>(W));
  const double zc = zs_[i];
  const int r = std::clamp(static_cast<int>(std::lround(f * p_.crease_arm / zc)), 2, 30);
  double worst = -std::numeric_limits<double>::infinity();
  for (int k = 0; k < 4; ++k) {
    const auto& d = kDirs[k];
    const bool diagonal = d[0] != 0 && d[1] != 0;
    const int rr = diagonal ? std::max(2, static_cast<int>(r / std::sqrt(2.0))) : r;
    const int xa = x - d[0] * rr, ya = y - d[1] * rr, xb = x + d[0] * rr, yb = y + d[1] * rr;
    if (xa < 0 || xb < 0 || xa >= W || xb >= W || ya < 0 || yb < 0 || ya >= H || yb >= H)
      continue;
    const size_t a = g_.Index(xa, ya), b = g_.Index(xb, yb);
    const double dist = rr * (diagonal ? std::sqrt(2.0) : 1.0);
    if (!g_.valid[a] || !g_.valid[b] || !continuous_(i, a, dist) || !continuous_(i, b, dist))
      continue;
    if (ends && (!(*ends)[a] || !(*ends)[b])) continue;
    const double z_chord = 2.0 / (1.0 / zs_[a] + 1.0 / zs_[b]);
    const double e = zc - z_chord - noise_scale * p_.crease_ratio * dist * zc / f;
    if (e > worst && direction) *direction = k;
    worst = std::max(worst, e);
  }
  *excess = worst;
  return std::isfinite(worst);
}

/// The test's own noise, measured on the plane (a plane has no crease): the 99th percentile of
/// the statistic there, over the chords whose ends are on the plane too (first), and the sensor's sigma at the plane's median depth (second), to
/// scale it to each pixel's depth. {-1, 1} where the plane shows too little.
std::pair<double, double> MeasuredCreaseNoise(const CreaseTest& test, const Support& support,
                                              const SegmentationParams& p, double f) {
  if (!p.cut_creases || support.plane_samples.size() < 200) return {-1, 1};
  std::vector<double> stat, depths;
  for (size_t i : support.plane_samples) {
    double e = 0;
    if (test.Concavity(i, 0.0, &e, &support.on_plane))
      stat.push_back(e), depths.push_back(test.smoothed(i));
  }
  if (stat.size() < 200) return {-1, 1};
  const size_t q = stat.size() * 99 / 100, m = depths.size() / 2;
  std::nth_element(stat.begin(), stat.begin() + static_cast<std::ptrdiff_t>(q), stat.end());
  std::nth_element(depths.begin(), depths.begin() + static_cast<std::ptrdiff_t>(m), depths.end());
  return {std::max(stat[q], 2e-4), p.sensor.Sigma(depths[m], f)};
}

/// Surfaces: connected continuous pixels off the creases; then the crease pixels join the surface
/// they are reached from first (breadth first, so a crease is shared at its middle), and those
/// reached from none are surfaces of their own. Per pixel a compact surface id (-1: none);
/// `count` set to the number of surfaces.
std::vector<int> LabelSurfaces(const DepthGrid& g, const Continuity& continuous,
                               const Support& support, const std::vector<uint8_t>& crease,
                               int* count) {
  std::vector<int> label(g.size(), -1);
  UnionFind uf(static_cast<int>(g.size()));
  UniteContinuous(g, continuous, uf, [&](size_t i) { return support.above[i] && !crease[i]; });
  std::vector<size_t> queue;
  queue.reserve(static_cast<size_t>(support.candidates));
  for (size_t i = 0; i < g.size(); ++i)
    if (support.above[i] && !crease[i]) label[i] = uf.Find(static_cast<int>(i)), queue.push_back(i);
  SpreadBreadthFirst(g, queue, [&](size_t i, size_t j) {
    if (!support.above[j] || label[j] >= 0 || !continuous(i, j, 1)) return false;
    label[j] = label[i];
    return true;
  });
  int S = 0;
  std::vector<int> ids(g.size(), -1);
  for (size_t i = 0; i < g.size(); ++i) {
    if (label[i] < 0) continue;
    int& id = ids[static_cast<size_t>(label[i])];
    if (id < 0) id = S++;
    label[i] = id;
  }
  *count = LabelUnreached(g, continuous, support.above, label, S);
  return label;
}

}  // namespace

std::vector<uint8_t> CreaseMask(const DepthGrid& g, const Continuity& continuous,
                                const std::vector<float>& smoothed, const Support& support,
                                const SegmentationParams& p, double* noise_out,
                                std::vector<uint8_t>* tested, std::vector<uint8_t>* line) {
  const CreaseTest test(g, continuous, smoothed, p);
  const double f = g.focal;
  const auto [measured, reference_sigma] = MeasuredCreaseNoise(test, support, p, f);
  if (noise_out) *noise_out = measured;
  std::vector<uint8_t> crease(g.size(), 0);
  if (tested) tested->assign(g.size(), 0);
  if (line) line->assign(g.size(), kNoCrease);
  if (p.cut_creases)
    for (size_t i = 0; i < g.size(); ++i) {
      if (!support.above[i]) continue;
      double e = 0;
      int across = 0;
      if (!test.Concavity(i, 1.0, &e, nullptr, &across)) continue;
      if (tested) (*tested)[i] = 1;
      const double z = g.z[i];
      const double noise = measured > 0
                               ? measured * p.sensor.Sigma(test.smoothed(i), f) / reference_sigma
                               : static_cast<float>(2 * p.sensor.Step(z, f) +
                                                    1.2 * p.sensor.Sigma(z, f));
      crease[i] = e > noise ? 1 : 0;
      if (line && crease[i]) (*line)[i] = static_cast<uint8_t>(across);
    }
  const int W = g.width;
  for (int pass = 0; pass < p.crease_dilation; ++pass) {
    std::vector<uint8_t> grown = crease;
    for (int y = 1; y + 1 < g.height; ++y)
      for (int x = 1; x + 1 < W; ++x) {
        const size_t i = g.Index(x, y);
        if (crease[i] || !support.above[i]) continue;
        grown[i] = crease[i - 1] | crease[i + 1] | crease[i - W] | crease[i + W];
      }
    crease.swap(grown);
  }
  return crease;
}

void AddGapBorders(const DepthGrid& g, const Continuity& continuous, int max_gap_px, int x, int y,
                   const std::vector<int>& label, BorderCounter& border) {
  const int W = g.width;
  const size_t i = g.Index(x, y);
  const int l = label[i];
  auto across = [&](int dx, int dy) {
    for (int k = 2; k <= max_gap_px + 1; ++k) {
      const int xx = x + k * dx, yy = y + k * dy;
      if (xx >= W || yy >= g.height) return;
      const size_t j = g.Index(xx, yy);
      if (g.valid[j - static_cast<size_t>(dx + dy * W)]) return;  // the gap ended short of j
      if (g.valid[j]) {
        const int m = label[j];
        if (continuous(i, j, k) && m >= 0 && m != l) border.Add(l, m);
        return;
      }
    }
  };
  if (x + 1 < W && !g.valid[i + 1]) across(1, 0);
  if (y + 1 < g.height && !g.valid[i + static_cast<size_t>(W)]) across(0, 1);
}

void AddPixelBorders(const DepthGrid& g, const Continuity& continuous, int x, int y,
                     const std::vector<int>& label, BorderCounter& border) {
  ForEachBorder(g, continuous, x, y, label, [&](int l, int m, size_t, size_t) { border.Add(l, m); });
}

void MergeSmallGroups(const std::vector<double>& area, const Borders& border, double min_area,
                      UnionFind& segments, std::vector<uint8_t>& dropped) {
  const int S = static_cast<int>(area.size());
  std::vector<std::vector<std::pair<int, int>>> neighbours(static_cast<size_t>(S));
  for (const auto& [ab, count] : border) {
    neighbours[static_cast<size_t>(ab.first)].push_back({ab.second, count});
    neighbours[static_cast<size_t>(ab.second)].push_back({ab.first, count});
  }
  std::vector<int> order(static_cast<size_t>(S));
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return area[static_cast<size_t>(a)] < area[static_cast<size_t>(b)];
  });
  std::vector<double> merged_area = area;
  for (int s : order) {
    if (merged_area[static_cast<size_t>(segments.Find(s))] >= min_area) continue;
    int best = -1, best_count = 0;
    for (const auto& [m, count] : neighbours[static_cast<size_t>(s)])
      if (!dropped[static_cast<size_t>(segments.Find(m))] && segments.Find(m) != segments.Find(s) &&
          count > best_count)
        best = m, best_count = count;
    if (best < 0) {
      dropped[static_cast<size_t>(segments.Find(s))] = 1;
      continue;
    }
    const double a = merged_area[static_cast<size_t>(segments.Find(s))] +
                     merged_area[static_cast<size_t>(segments.Find(best))];
    segments.Unite(s, best);
    merged_area[static_cast<size_t>(segments.Find(s))] = a;
  }
}

PixelGroups CreaseSurfaces(const DepthGrid& g, const Continuity& continuous,
                           const Support& support, const SegmentationParams& p,
                           Segmentation& out) {
  const std::vector<uint8_t> crease = CreaseMask(g, continuous, SmoothedDepth(g, continuous),
                                                 support, p, &out.crease_noise, nullptr, nullptr);
  int S = 0;
  const std::vector<int> label = LabelSurfaces(g, continuous, support, crease, &S);
  std::vector<double> area(static_cast<size_t>(S), 0.0);
  BorderCounter counter(S);
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) {
      const size_t i = g.Index(x, y);
      if (label[i] < 0) continue;
      area[static_cast<size_t>(label[i])] += PixelArea(g.z[i], g.focal);
      AddPixelBorders(g, continuous, x, y, label, counter);
      AddGapBorders(g, continuous, p.max_gap_px, x, y, label, counter);
    }
  const Borders border = counter.Finish();
  UnionFind segments(S);
  std::vector<uint8_t> dropped(static_cast<size_t>(S), 0);
  MergeSmallGroups(area, border, p.min_segment_area, segments, dropped);
  auto is_dropped = [&](int l) { return dropped[static_cast<size_t>(segments.Find(l))] != 0; };
  UnionFind clusters(S);  // surfaces that share a continuous border
  for (const auto& [ab, count] : border)
    if (!is_dropped(ab.first) && !is_dropped(ab.second)) clusters.Unite(ab.first, ab.second);
  if (!p.cut_creases)  // without creases a surface is a whole cluster
    for (const auto& [ab, count] : border) segments.Unite(ab.first, ab.second);
  PixelGroups groups;
  groups.segment.assign(g.size(), -1), groups.cluster.assign(g.size(), -1);
  for (size_t i = 0; i < g.size(); ++i) {
    const int l = label[i];
    if (l < 0 || is_dropped(l)) continue;
    groups.segment[i] = segments.Find(l);
    groups.cluster[i] = clusters.Find(segments.Find(l));
  }
  return groups;
}

}  // namespace stablegrasp::perception::detail
