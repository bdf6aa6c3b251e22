// The grey image's edges (OpenCV's Canny and Sobel stay in this file) and the convex segmenter's
// cuts along them.

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "perception/segmenters.h"

namespace stablegrasp::perception::detail {

EdgeMap ImageEdges(const core::GrayImage* gray, int width, int height, const ImageCutParams& p) {
  if (!p.enabled || gray == nullptr || gray->width != width || gray->height != height ||
      gray->empty())
    return {};
  const cv::Mat image(height, width, CV_8UC1, const_cast<uint8_t*>(gray->data.data()));
  cv::Mat edges, gx, gy;
  cv::Canny(image, edges, p.canny_low, p.canny_high, 3, true);
  cv::Sobel(image, gx, CV_32F, 1, 0, 3);
  cv::Sobel(image, gy, CV_32F, 0, 1, 3);
  EdgeMap out;
  out.edge.assign(static_cast<size_t>(width) * height, 0);
  out.angle.assign(out.edge.size(), 0.0f);
  constexpr float kPi = std::numbers::pi_v<float>;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      if (edges.at<uint8_t>(y, x) == 0) continue;
      const size_t i = static_cast<size_t>(y) * width + x;
      out.edge[i] = 1;
      float a = std::atan2(gy.at<float>(y, x), gx.at<float>(y, x)) + kPi / 2;  // along the edge
      while (a >= kPi) a -= kPi;
      while (a < 0) a += kPi;
      out.angle[i] = a;
    }
  return out;
}

namespace {

/// The connected pieces (continuous 4-neighbours) of `pixels` off the image edges: per pixel of
/// the grid the piece's index (-1 elsewhere), and the pieces' sizes.
std::vector<int> Pieces(const DepthGrid& g, const Continuity& continuous, const EdgeMap& edges,
                        const std::vector<size_t>& pixels, std::vector<int>& piece,
                        std::vector<int>& member) {
  std::vector<int> size;
  for (size_t i : pixels) member[i] = 1;
  for (size_t start : pixels) {
    if (edges.edge[start] || piece[start] >= 0) continue;
    const int id = static_cast<int>(size.size());
    std::vector<size_t> queue{start};
    piece[start] = id;
    SpreadBreadthFirst(g, queue, [&](size_t i, size_t j) {
      if (!member[j] || edges.edge[j] || piece[j] >= 0 || !continuous(i, j, 1)) return false;
      piece[j] = id;
      return true;
    });
    size.push_back(static_cast<int>(queue.size()));
  }
  return size;
}

/// Whether a crease pixel within two pixels of an edge pixel between two big pieces runs the
/// edge's way, at `min` such pixels.
bool ContinuesACrease(const DepthGrid& g, const EdgeMap& edges,
                      const std::vector<uint8_t>& crease_line, const std::vector<size_t>& pixels,
                      const std::vector<int>& piece, const std::vector<uint8_t>& big,
                      const ImageCutParams& p) {
  static const float kLine[4] = {0.5f * std::numbers::pi_v<float>, 0.0f,
                                 0.75f * std::numbers::pi_v<float>, 0.25f * std::numbers::pi_v<float>};
  const float max_turn = static_cast<float>(p.max_turn_deg * std::numbers::pi / 180);
  int continuing = 0;
  for (size_t i : pixels) {
    if (!edges.edge[i]) continue;
    const int x = static_cast<int>(i % static_cast<size_t>(g.width)),
              y = static_cast<int>(i / static_cast<size_t>(g.width));
    int touches = 0;  // big pieces beside this edge pixel (bit 0: one, bit 1: two or more)
    int first = -1;
    bool near_crease = false;
    for (int dy = -2; dy <= 2; ++dy)
      for (int dx = -2; dx <= 2; ++dx) {
        const int xx = x + dx, yy = y + dy;
        if (xx < 0 || yy < 0 || xx >= g.width || yy >= g.height) continue;
        const size_t j = g.Index(xx, yy);
        const int k = piece[j];
        if (k >= 0 && big[static_cast<size_t>(k)] && std::abs(dx) <= 1 && std::abs(dy) <= 1) {
          if (first < 0) first = k, touches = 1;
          else if (k != first) touches = 2;
        }
        if (crease_line[j] == kNoCrease) continue;
        float turn = std::abs(edges.angle[i] - kLine[crease_line[j]]);
        turn = std::min(turn, std::numbers::pi_v<float> - turn);
        near_crease |= turn <= max_turn;
      }
    continuing += touches == 2 && near_crease ? 1 : 0;
  }
  return continuing >= p.min_continuing_pixels;
}

/// Gives every pixel of `pixels` not in a big piece the piece it is reached from first (breadth
/// first from the big pieces, over 8-neighbours).
void FillFromBigPieces(const DepthGrid& g, const std::vector<size_t>& pixels,
                       const std::vector<uint8_t>& big, std::vector<int>& piece,
                       const std::vector<int>& member) {
  std::vector<size_t> queue;
  for (size_t i : pixels) {
    if (piece[i] >= 0 && big[static_cast<size_t>(piece[i])]) queue.push_back(i);
    else piece[i] = -1;
  }
  for (size_t q = 0; q < queue.size(); ++q) {
    const size_t i = queue[q];
    const int x = static_cast<int>(i % static_cast<size_t>(g.width)),
              y = static_cast<int>(i / static_cast<size_t>(g.width));
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int xx = x + dx, yy = y + dy;
        if (xx < 0 || yy < 0 || xx >= g.width || yy >= g.height) continue;
        const size_t j = g.Index(xx, yy);
        if (!member[j] || piece[j] >= 0) continue;
        piece[j] = piece[i], queue.push_back(j);
      }
  }
}

}  // namespace

void CutAlongImageEdges(const DepthGrid& g, const Continuity& continuous, const EdgeMap& edges,
                        const std::vector<uint8_t>& crease_line, const ImageCutParams& p,
                        int min_piece_pixels, PixelGroups& groups) {
  int next = 0;
  std::vector<std::vector<size_t>> by_segment;
  for (size_t i = 0; i < g.size(); ++i) {
    const int s = groups.segment[i];
    if (s < 0) continue;
    next = std::max(next, s + 1);
    if (by_segment.size() <= static_cast<size_t>(s)) by_segment.resize(static_cast<size_t>(s) + 1);
    by_segment[static_cast<size_t>(s)].push_back(i);
  }
  groups.image_cut.assign(static_cast<size_t>(next), 0);
  std::vector<int> piece(g.size(), -1), member(g.size(), 0);
  for (size_t s = 0; s < by_segment.size(); ++s) {
    const std::vector<size_t>& pixels = by_segment[s];
    if (pixels.size() < 2 * static_cast<size_t>(min_piece_pixels)) continue;
    const auto on_edge = std::count_if(pixels.begin(), pixels.end(),
                                       [&](size_t i) { return edges.edge[i] != 0; });
    if (on_edge < p.min_continuing_pixels) continue;  // no cut long enough to continue a crease
    const std::vector<int> size = Pieces(g, continuous, edges, pixels, piece, member);
    const double least = std::max<double>(min_piece_pixels, p.min_piece_share * pixels.size());
    std::vector<uint8_t> big(size.size(), 0);
    int bigs = 0;
    for (size_t k = 0; k < size.size(); ++k) bigs += big[k] = size[k] >= least ? 1 : 0;
    if (bigs >= 2 && ContinuesACrease(g, edges, crease_line, pixels, piece, big, p)) {
      FillFromBigPieces(g, pixels, big, piece, member);
      std::vector<int> id(size.size(), -1);
      for (size_t i : pixels) {
        int& k = id[static_cast<size_t>(piece[i])];
        if (k < 0) k = next++, groups.image_cut.push_back(1);
        groups.segment[i] = k;
      }
    }
    for (size_t i : pixels) piece[i] = -1, member[i] = 0;
  }
}

}  // namespace stablegrasp::perception::detail
