#include <algorithm>
#include <chrono>
#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "core/process.h"
#include "perception/segmentation.h"
#include "registration/prior_registration.h"
#include "registration/search_context.h"

namespace stablegrasp::registration {
namespace {

/// Calls `f(q)` for each pixel index q of an image `width` wide within two pixels of `pixel` in x
/// and y (itself included; rows past the bottom are the caller's to reject, by finding nothing
/// there).
template <class F>
void ForNearPixels(int pixel, int width, F&& f) {
  const int px = pixel % width, py = pixel / width;
  for (int dy = -2; dy <= 2; ++dy)
    for (int dx = -2; dx <= 2; ++dx)
      if (px + dx >= 0 && px + dx < width && py + dy >= 0) f((py + dy) * width + px + dx);
}

/// The connected pieces of a cloud from a depth image: points are linked when their pixels are
/// at most two apart (a missing return between them) and the points at most `link` (m). Indices
/// into `c`, largest piece first (ties by first index: deterministic).
std::vector<std::vector<int>> ConnectedPieces(const perception::Cloud& c, const Observation& obs,
                                              double link) {
  const int n = c.size();
  const int width = obs.depth != nullptr ? obs.depth->width : 0;
  std::vector<std::vector<int>> pieces;
  if (n == 0) return pieces;
  if (width <= 0 || static_cast<int>(c.pixels.size()) != n) {  // no pixels: one piece
    std::vector<int> all(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) all[static_cast<size_t>(i)] = i;
    return {all};
  }
  std::unordered_map<int, int> at_pixel;
  for (int i = 0; i < n; ++i) at_pixel.emplace(c.pixels[static_cast<size_t>(i)], i);
  std::vector<int> piece_of(static_cast<size_t>(n), -1);
  for (int seed = 0; seed < n; ++seed) {
    if (piece_of[static_cast<size_t>(seed)] >= 0) continue;
    const int id = static_cast<int>(pieces.size());
    std::vector<int> members{seed}, todo{seed};
    piece_of[static_cast<size_t>(seed)] = id;
    while (!todo.empty()) {
      const int i = todo.back();
      todo.pop_back();
      ForNearPixels(c.pixels[static_cast<size_t>(i)], width, [&](int q) {
        const auto it = at_pixel.find(q);
        if (it == at_pixel.end() || piece_of[static_cast<size_t>(it->second)] >= 0) return;
        if ((c.points.col(it->second) - c.points.col(i)).norm() > link) return;
        piece_of[static_cast<size_t>(it->second)] = id;
        members.push_back(it->second);
        todo.push_back(it->second);
      });
    }
    std::sort(members.begin(), members.end());
    pieces.push_back(std::move(members));
  }
  std::stable_sort(pieces.begin(), pieces.end(),
                   [](const auto& a, const auto& b) { return a.size() > b.size(); });
  return pieces;
}

/// 0 .. n-1 without the sorted indices `without`.
std::vector<int> Complement(int n, const std::vector<int>& without) {
  std::vector<int> out;
  for (int i = 0; i < n; ++i)
    if (!std::binary_search(without.begin(), without.end(), i)) out.push_back(i);
  return out;
}

/// k-means on the xy coordinates, seeded by farthest points (deterministic).
std::vector<std::vector<int>> SplitTopView(const perception::Cloud& c, int k) {
  const int n = c.size();
  std::vector<Eigen::Vector2d> centres{c.points.col(0).head<2>()};
  while (static_cast<int>(centres.size()) < k) {
    int far = 0;
    double best = -1;
    for (int i = 0; i < n; ++i) {
      double d = 1e9;
      for (const auto& m : centres) d = std::min(d, (c.points.col(i).head<2>() - m).squaredNorm());
      if (d > best) best = d, far = i;
    }
    centres.push_back(c.points.col(far).head<2>());
  }
  std::vector<int> label(static_cast<size_t>(n), 0);
  for (int it = 0; it < 20; ++it) {
    for (int i = 0; i < n; ++i) {
      double best = 1e9;
      for (int j = 0; j < k; ++j) {
        const double d =
            (c.points.col(i).head<2>() - centres[static_cast<size_t>(j)]).squaredNorm();
        if (d < best) best = d, label[static_cast<size_t>(i)] = j;
      }
    }
    std::vector<Eigen::Vector2d> sum(static_cast<size_t>(k), Eigen::Vector2d::Zero());
    std::vector<int> count(static_cast<size_t>(k), 0);
    for (int i = 0; i < n; ++i)
      sum[static_cast<size_t>(label[static_cast<size_t>(i)])] += c.points.col(i).head<2>(),
          ++count[static_cast<size_t>(label[static_cast<size_t>(i)])];
    for (int j = 0; j < k; ++j)
      if (count[static_cast<size_t>(j)] > 0)
        centres[static_cast<size_t>(j)] =
            sum[static_cast<size_t>(j)] / count[static_cast<size_t>(j)];
  }
  std::vector<std::vector<int>> parts(static_cast<size_t>(k));
  for (int i = 0; i < n; ++i)
    parts[static_cast<size_t>(label[static_cast<size_t>(i)])].push_back(i);
  return parts;
}

/// Split candidates from the segmentation's surfaces (Observation::surfaces): each surface of
/// `c` with at least `min_points` points, and each union of two surfaces whose pixels come within
/// two of each other. Indices into `c`; none without surfaces or pixels.
std::vector<std::vector<int>> SurfaceParts(const perception::Cloud& c, const Observation& obs,
                                           int min_points) {
  std::vector<std::vector<int>> out;
  const core::Image<int32_t>* labels = obs.surfaces;
  if (labels == nullptr || labels->empty() || static_cast<int>(c.pixels.size()) != c.size())
    return out;
  const int width = labels->width;
  std::map<int32_t, std::vector<int>> by_surface;
  std::unordered_map<int, int32_t> surface_at;  // pixel -> surface, of c's points
  for (int i = 0; i < c.size(); ++i) {
    const int pixel = c.pixels[static_cast<size_t>(i)];
    if (pixel < 0 || static_cast<size_t>(pixel) >= labels->data.size()) continue;
    const int32_t s = labels->data[static_cast<size_t>(pixel)];
    if (s <= 0) continue;
    by_surface[s].push_back(i);
    surface_at.emplace(pixel, s);
  }
  if (by_surface.size() < 2) return out;
  std::set<std::pair<int32_t, int32_t>> touching;
  for (const auto& [pixel, s] : surface_at)
    ForNearPixels(pixel, width, [&, s = s](int q) {
      const auto it = surface_at.find(q);
      if (it != surface_at.end() && it->second > s) touching.emplace(s, it->second);
    });
  for (const auto& [s, idx] : by_surface)
    if (static_cast<int>(idx.size()) >= min_points) out.push_back(idx);
  for (const auto& [a, b] : touching) {
    std::vector<int> both = by_surface[a];
    both.insert(both.end(), by_surface[b].begin(), by_surface[b].end());
    std::sort(both.begin(), both.end());
    if (static_cast<int>(both.size()) >= min_points) out.push_back(std::move(both));
  }
  return out;
}

/// Points a part of a touching cluster needs to be tried as a product.
constexpr int kMinPartPoints = 30;
/// A piece's pose is kept as a product when its likelihood is at least this (RegisterPieces).
constexpr double kMinPieceScore = 0.2;
/// A candidate whose pose explains the depth well (likelihood kTrimScore or more) and fails by
/// missing a little of its part only (at most twice max_missed) is tried again on the points its
/// render covers.
constexpr double kTrimScore = 0.5;
/// A piece whose best pose fails yet scores at least this is split (RegisterPieces).
constexpr double kSplitPieceScore = 0.3;

/// The parts of a split are registered without the allowance for a missing top: a fragment of
/// an unknown product is lower than most models and, allowed to be, fits pieces of them.
PriorRegistrationParams SplitParams(PriorRegistrationParams split) {
  split.max_top_missing = 0;
  return split;
}

/// The candidates' search is narrower (fewer resting poses, hypotheses and ICP points): it only
/// has to tell which part is a product. It keeps recall at a fraction of the full search's time
/// (docs/results.md, "Code comments").
PriorRegistrationParams QuickParams(const PriorRegistrationParams& p) {
  PriorRegistrationParams quick = SplitParams(p);
  quick.image_refine_candidates = 0;
  quick.refine_candidates = std::min(p.refine_candidates, 4);
  quick.max_resting_poses = std::min(p.max_resting_poses, 8);
  quick.coarse_shift_iterations = 0;
  quick.icp_points = std::min(p.icp_points, 200);
  quick.max_tilt_deg = 0;  // the chosen one's points get the tilt refinement too
  return quick;
}

/// RegisterTouching's state, shared by its stages: the parameters at the cluster's depth (every
/// search but one has its parts on the plane), the time of every registration (shared among the
/// results) and the current product's time window.
struct TouchingSearch {
  const ModelLibrary& library;
  const Observation& obs;
  PriorRegistrationParams p;
  PriorRegistrationParams split{SplitParams(p)};
  PriorRegistrationParams quick{QuickParams(p)};
  RegistrationTimes total{};
  std::optional<core::Clock::time_point> window{};
  bool cut{false};  ///< The budget ended the split early.

  // Each product has max_product_ms: the search until the first product is found (the whole
  // cluster, then its split, then the feature fallback), and then until each next one.
  void OpenWindow() {
    if (p.max_product_ms > 0)
      window = core::WorkClock::Now() +
               std::chrono::microseconds(static_cast<int64_t>(1e3 * p.max_product_ms));
  }
  std::optional<core::Clock::time_point> Deadline() const {
    return window && (!p.deadline || *window < *p.deadline) ? window : p.deadline;
  }
  bool Expired() const { return core::Past(Deadline()); }
  PriorRegistration Register(const perception::Cloud& points, PriorRegistrationParams q) {
    q.deadline = Deadline();
    PriorRegistration r = RegisterWithRestingPrior(points, library, obs, q);
    total += r.times;
    return r;
  }
  // What neither a resting pose nor a split explains may be a part that does not lie on the belt
  // (leaning, tilted). Trying this before the split would find such a part whole, but it is much
  // slower on touching products (every touching cluster would pay for it; docs/results.md,
  // "Code comments").
  void Fallback(const perception::Cloud& points, PriorRegistration& result) {
    PriorRegistrationParams q = p;
    q.deadline = Deadline();
    if (p.point_pair_fallback) {
      PriorRegistration f = RegisterByPointPairs(points, library, obs, q);
      total += f.times;
      if (f.found) {
        result = std::move(f);
        return;
      }
      result.budget_cut = result.budget_cut || f.budget_cut;
    }
    if (!p.feature_fallback) return;
    PriorRegistration f = RegisterByFeatures(points, library, obs, q);
    total += f.times;
    if (f.found)
      result = std::move(f);
    else
      result.budget_cut = result.budget_cut || f.budget_cut;
  }
  std::vector<PriorRegistration> Shared(std::vector<PriorRegistration> results) const {
    RegistrationTimes each = total;
    const double n = static_cast<double>(results.size());
    each.search /= n, each.icp /= n, each.verify /= n, each.features /= n;
    for (auto& r : results) r.times = each;
    return results;
  }
  /// The points of `c` that r's posed model does not come within 1.5 inlier distances of
  /// (indices into c).
  std::vector<int> Unexplained(const PriorRegistration& r, const perception::Cloud& c) const {
    const double reach = 1.5 * p.inlier_distance;
    const core::Pose X_OC = r.X_CO.inverse();
    std::vector<int> rest;
    double d2 = 0;
    for (int i = 0; i < c.size(); ++i)
      if (library.model(r.model).grid.Nearest(X_OC * c.points.col(i), reach, &d2) < 0)
        rest.push_back(i);
    return rest;
  }
  std::vector<int> Covered(const perception::Cloud& c, const PriorRegistration& r) const;
  bool Trimmable(const PriorRegistration& r) const {
    return !r.found && r.model >= 0 && r.score >= kTrimScore && r.missed > p.max_missed &&
           r.missed <= 2 * p.max_missed && r.fitness >= p.min_fitness &&
           r.contradicted <= p.max_contradicted && r.explained >= p.min_explained;
  }
};

/// The points of `c` whose pixels r's render covers (indices into c): without the few pixels of
/// a neighbour's fringe that a part or piece holds, which fail `missed` on a small product. All
/// of them without pixels.
std::vector<int> TouchingSearch::Covered(const perception::Cloud& c,
                                         const PriorRegistration& r) const {
  if (static_cast<int>(c.pixels.size()) != c.size()) return Complement(c.size(), {});
  const Verification v = VerifyByRendering(library.model(r.model), r.X_CO, obs,
                                           ClusterPixels(c, obs), p.depth_tolerance, p.sensor);
  std::vector<int> missed = v.missed_pixels;
  std::sort(missed.begin(), missed.end());
  std::vector<int> out;
  for (int i = 0; i < c.size(); ++i)
    if (!std::binary_search(missed.begin(), missed.end(), c.pixels[static_cast<size_t>(i)]))
      out.push_back(i);
  return out;
}

/// Parts of the remaining points, each quickly registered.
struct Candidates {
  std::vector<PriorRegistration> results;
  std::vector<std::vector<int>> points;  ///< Indices into `remaining`; empty: all of them.

  void Add(TouchingSearch& s, const perception::Cloud& remaining, std::vector<int> idx) {
    results.push_back(s.Register(perception::Subset(remaining, idx), s.quick));
    points.push_back(std::move(idx));
  }
};

/// The candidate that explains the most of the remaining points with a verified pose.
struct Choice {
  int best{-1};
  double key{0};
};

/// Raises `choice` to the candidates from `from` on.
void Choose(const TouchingSearch& s, const Candidates& c, const perception::Cloud& remaining,
            size_t from, Choice& choice) {
  for (size_t k = from; k < c.results.size(); ++k) {
    if (!c.results[k].found) continue;
    const double explained = static_cast<double>(remaining.size()) -
                             static_cast<double>(s.Unexplained(c.results[k], remaining).size());
    const double key = explained * c.results[k].score;
    if (key > choice.key) choice.key = key, choice.best = static_cast<int>(k);
  }
}

/// The remaining points as a whole (once a product was found) and their top-view k-means parts,
/// k = 2 .. max_parts.
Candidates SplitCandidates(TouchingSearch& s, const perception::Cloud& remaining, bool first,
                           int max_parts) {
  Candidates c;
  if (!first) {
    c.results.push_back(s.Register(remaining, s.quick));
    c.points.emplace_back();
  }
  for (int k = 2; k <= max_parts; ++k) {
    if (remaining.size() < 2 * k * kMinPartPoints) break;
    if (s.Expired()) {  // the candidates so far compete
      s.cut = true;
      break;
    }
    for (auto& idx : SplitTopView(remaining, k))
      if (static_cast<int>(idx.size()) >= kMinPartPoints && !s.Expired())
        c.Add(s, remaining, std::move(idx));
  }
  return c;
}

/// The segmentation's surfaces, one by one and in adjacent pairs, as products (a k-means part
/// cuts across products, and one that holds a neighbour's pixels fails `missed`).
void AddSurfaceCandidates(TouchingSearch& s, const perception::Cloud& remaining, Candidates& c) {
  for (auto& idx : SurfaceParts(remaining, s.obs, kMinPartPoints)) {
    if (static_cast<int>(idx.size()) == remaining.size()) continue;
    if (s.Expired()) {
      s.cut = true;
      break;
    }
    c.Add(s, remaining, std::move(idx));
  }
}

/// The well-explained candidates before `from` (Trimmable) without the fringe their parts hold.
void AddTrimmedCandidates(TouchingSearch& s, const perception::Cloud& remaining, size_t from,
                          Candidates& c) {
  for (size_t k = 0; k < from && !s.Expired(); ++k) {
    if (!s.Trimmable(c.results[k])) continue;
    const perception::Cloud part =
        c.points[k].empty() ? remaining : perception::Subset(remaining, c.points[k]);
    std::vector<int> idx;  // into `remaining`
    for (const int i : s.Covered(part, c.results[k]))
      idx.push_back(c.points[k].empty() ? i : c.points[k][static_cast<size_t>(i)]);
    if (static_cast<int>(idx.size()) >= kMinPartPoints &&
        idx.size() < static_cast<size_t>(part.size()))
      c.Add(s, remaining, std::move(idx));
  }
}

/// The next product of `remaining`, registered again with image refinement: the candidate that
/// explains most, or of the surfaces, or (`first`: none found before, as the pieces below get a
/// wider search) of the trimmed candidates. Nothing when none verifies.
std::optional<PriorRegistration> NextProduct(TouchingSearch& s, const perception::Cloud& remaining,
                                             bool first, int max_parts) {
  Candidates c = SplitCandidates(s, remaining, first, max_parts);
  Choice choice;
  Choose(s, c, remaining, 0, choice);
  if (choice.best < 0) {
    const size_t from = c.results.size();
    AddSurfaceCandidates(s, remaining, c);
    Choose(s, c, remaining, from, choice);
  }
  if (choice.best < 0 && first) {
    const size_t from = c.results.size();
    AddTrimmedCandidates(s, remaining, from, c);
    Choose(s, c, remaining, from, choice);
  }
  if (choice.best < 0) return std::nullopt;
  PriorRegistration chosen = c.results[static_cast<size_t>(choice.best)];
  const std::vector<int>& idx = c.points[static_cast<size_t>(choice.best)];
  if (s.p.image_refine_candidates > 0) {
    const PriorRegistration again =
        s.Register(idx.empty() ? remaining : perception::Subset(remaining, idx), s.split);
    if (again.found) chosen = again;
  }
  return chosen;
}

/// Several products: register the best one, remove the points it explains, go on with the rest
/// (`remaining` ends as the points none of the products found explains). A model placed at the
/// centroid of two products fits neither, so the candidates for the next product come from the
/// remaining points and from their top-view k-means parts. Candidates skip the image refinement
/// (there are up to 20 per product); the chosen one's points get it.
std::vector<PriorRegistration> SplitProducts(TouchingSearch& s, perception::Cloud& remaining,
                                             int max_parts) {
  std::vector<PriorRegistration> found;
  while (static_cast<int>(found.size()) < max_parts && remaining.size() >= kMinPartPoints) {
    if (s.Expired()) {
      s.cut = true;
      break;
    }
    std::optional<PriorRegistration> chosen = NextProduct(s, remaining, found.empty(), max_parts);
    if (!chosen) break;
    const std::vector<int> rest = s.Unexplained(*chosen, remaining);
    found.push_back(std::move(*chosen));
    remaining = perception::Subset(remaining, rest);
    s.OpenWindow();
  }
  return found;
}

// What is left: the fringes of the products found and any product the split did not find (a
// small one beside large ones, or one whose resting pose the candidates' narrower search does
// not try). Each connected piece of it big enough to be a product gets the full search, and is
// kept when its likelihood is at least kMinPieceScore (pieces of a product no model knows,
// fitted by small models, score below it; a right pose of a piece scores above it, and a higher
// bar lost one: docs/results.md, "Code comments"). When
// the points no piece explains are a tenth of the cluster or more (less is fringe), they are
// reported as a product no model explains.
//
// A piece whose best pose fails the thresholds yet explains the depth well (likelihood at least
// kSplitPieceScore; pieces of an unknown product score well below it, as above) holds more than
// one product: a second product touching it (two blob-b side by side, which one pose straddles) or
// a neighbour's fringe. Its parts are tried as products (the points its best pose explains,
// those its render covers, and its top-view k-means parts, k = 2, 3); the one that explains
// most (as above) is kept and the piece's other points go on as a piece.

/// The parts of piece `c` tried as products when its best pose `r` straddles more than one.
std::vector<std::vector<int>> PieceParts(const TouchingSearch& s, const perception::Cloud& c,
                                         const PriorRegistration& r) {
  std::vector<std::vector<int>> parts;
  const std::vector<int> out = s.Unexplained(r, c);
  if (!out.empty()) parts.push_back(Complement(c.size(), out));
  parts.push_back(s.Covered(c, r));
  for (int k = 2; k <= 3 && c.size() >= 2 * k * kMinPartPoints; ++k)
    for (auto& idx : SplitTopView(c, k)) parts.push_back(std::move(idx));
  std::erase_if(parts, [&](const auto& idx) {
    return static_cast<int>(idx.size()) < kMinPartPoints ||
           static_cast<int>(idx.size()) == c.size();
  });
  return parts;
}

/// The part of `piece_points` that explains most with a pose of kMinPieceScore or more, and the
/// piece's points it does not explain (indices into piece_points); nothing when none does.
std::optional<std::pair<PriorRegistration, std::vector<int>>> SplitPiece(
    TouchingSearch& s, const perception::Cloud& piece_points, const PriorRegistration& r) {
  std::optional<std::pair<PriorRegistration, std::vector<int>>> best;
  double best_key = 0;
  for (const std::vector<int>& part : PieceParts(s, piece_points, r)) {
    if (s.Expired()) break;
    PriorRegistration q = s.Register(perception::Subset(piece_points, part), s.split);
    if (!q.found || q.score < kMinPieceScore) continue;
    std::vector<int> out = s.Unexplained(q, piece_points);
    const double key = static_cast<double>(piece_points.size() - out.size()) * q.score;
    if (key > best_key) best_key = key, best.emplace(std::move(q), std::move(out));
  }
  return best;
}

/// Registers one piece (indices into `remaining`): its products go to `found`, the points a split
/// leaves to `pieces`. False when no product explains it; `why` then keeps the first such
/// piece's result.
bool RegisterPiece(TouchingSearch& s, const perception::Cloud& remaining,
                   const std::vector<int>& piece, std::vector<PriorRegistration>& found,
                   std::vector<std::vector<int>>& pieces, PriorRegistration& why) {
  const perception::Cloud piece_points = perception::Subset(remaining, piece);
  PriorRegistration r = s.Register(piece_points, s.split);
  if (r.found && r.score >= kMinPieceScore) {
    found.push_back(std::move(r));
    return true;
  }
  if (!r.found && r.model >= 0 && r.score >= kSplitPieceScore) {
    if (auto best = SplitPiece(s, piece_points, r)) {
      std::vector<int> rest;  // indices into `remaining`
      for (const int i : best->second) rest.push_back(piece[static_cast<size_t>(i)]);
      found.push_back(std::move(best->first));
      if (!rest.empty()) pieces.push_back(std::move(rest));
      return true;
    }
  }
  if (r.found) {
    r.found = false;
    r.reason =
        "its best pose explains the depth too little (likelihood " + std::to_string(r.score) + ")";
  }
  if (why.reason.empty()) why = std::move(r);
  return false;
}

/// The points of `left` (indices into `remaining`) as a product no model explains (after the
/// feature fallback); `why` is the largest unexplained piece's result.
PriorRegistration LeftUnexplained(TouchingSearch& s, const perception::Cloud& remaining,
                                  std::vector<int> left, PriorRegistration why) {
  std::sort(left.begin(), left.end());
  PriorRegistration rest = std::move(why);
  if (rest.reason.empty())
    rest.reason = "in pieces of under " + std::to_string(kMinPartPoints) + " points";
  if (s.cut || s.Expired()) {
    rest.budget_cut = true;
    rest.reason = "the time budget ran out";
  } else {
    s.Fallback(perception::Subset(remaining, left), rest);
  }
  if (!rest.found)
    rest.reason = std::to_string(left.size()) + " of the cluster's points left unexplained (" +
                  rest.reason + ")";
  return rest;
}

/// Each connected piece of `remaining` (the points the split left) as a product, appended to
/// `found`; what no piece explains, when it is a tenth of the cluster's `cluster_points` or more.
void RegisterPieces(TouchingSearch& s, const perception::Cloud& remaining, int cluster_points,
                    std::vector<PriorRegistration>& found) {
  std::vector<int> left;  // indices into `remaining` that no piece's model explains
  PriorRegistration why;  // the largest unexplained piece's result
  std::vector<std::vector<int>> pieces = ConnectedPieces(remaining, s.obs, 2 * s.p.inlier_distance);
  for (size_t next = 0; next < pieces.size(); ++next) {
    const std::vector<int> piece = pieces[next];  // a copy: `pieces` may grow below
    if (static_cast<int>(piece.size()) >= kMinPartPoints && !s.cut && !s.Expired() &&
        RegisterPiece(s, remaining, piece, found, pieces, why))
      continue;
    left.insert(left.end(), piece.begin(), piece.end());
  }
  if (static_cast<int>(left.size()) >= kMinPartPoints &&
      static_cast<int>(left.size()) > static_cast<int>(0.1 * cluster_points))
    found.push_back(LeftUnexplained(s, remaining, std::move(left), std::move(why)));
}

}  // namespace

std::vector<PriorRegistration> RegisterTouching(const perception::Cloud& cluster,
                                                const ModelLibrary& library, const Observation& obs,
                                                const PriorRegistrationParams& params,
                                                int max_parts) {
  // Every search but one has its parts on the plane.
  PriorRegistrationParams p = AtClusterDepth(params, cluster, obs);
  p.sunk = false;
  TouchingSearch s{library, obs, p};
  s.OpenWindow();
  PriorRegistration whole = s.Register(cluster, p);
  if (whole.found) return s.Shared({whole});
  if (params.max_sink > 0 && !s.Expired()) {
    // A single part standing lower than the plane (its top below its resting poses').
    PriorRegistrationParams sunk = p;
    sunk.sunk = true;
    PriorRegistration lower = s.Register(cluster, sunk);
    if (lower.found) return s.Shared({lower});
    whole.budget_cut = whole.budget_cut || lower.budget_cut;
  }
  if (s.Expired()) {
    whole.budget_cut = true;
    return s.Shared({whole});
  }
  perception::Cloud remaining = cluster;
  std::vector<PriorRegistration> found = SplitProducts(s, remaining, max_parts);
  if (found.empty()) {
    if (!s.cut && !s.Expired()) s.Fallback(cluster, whole);
    whole.budget_cut = whole.budget_cut || s.cut;
    return s.Shared({whole});
  }
  RegisterPieces(s, remaining, cluster.size(), found);
  return s.Shared(std::move(found));
}

}  // namespace stablegrasp::registration
