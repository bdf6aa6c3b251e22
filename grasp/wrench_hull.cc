#include "grasp/wrench_hull.h"

#include <libqhullcpp/Qhull.h>
#include <libqhullcpp/QhullError.h>
#include <libqhullcpp/QhullFacetList.h>

#include <algorithm>
#include <limits>
#include <sstream>
#include <vector>

namespace stablegrasp::grasp {

namespace {

/// The hull with qhull `options`; false (with the reason) when qhull gives up.
bool RunHull(std::vector<double>& coords, int k, const char* options, WrenchHull& out) {
  std::ostringstream messages;
  try {
    orgQhull::Qhull qhull;
    qhull.setErrorStream(&messages);
    qhull.setOutputStream(&messages);
    qhull.runQhull("wrenches", 6, k, coords.data(), options);
    double nearest = std::numeric_limits<double>::infinity();
    out.facets = 0;
    for (const orgQhull::QhullFacet& facet : qhull.facetList()) {
      if (!facet.isGood()) continue;
      // Inside points satisfy normal . x + offset < 0, so the origin is at distance -offset.
      nearest = std::min(nearest, -facet.hyperplane().offset());
      ++out.facets;
    }
    out.full_dimensional = out.facets > 0;
    out.signed_distance = nearest;
    return true;
  } catch (const orgQhull::QhullError& e) {
    std::string what = e.what();
    out.reason = what.substr(0, what.find('\n'));
    return false;
  }
}

}  // namespace

WrenchHull AnalyzeWrenchHull(const Wrenches& w, double tolerance, bool merged_only) {
  WrenchHull out;
  const int k = static_cast<int>(w.cols());
  if (k < 7) {
    out.reason = "fewer than 7 primitive wrenches cannot enclose the origin in 6-D";
    return out;
  }
  std::vector<double> coords(w.data(), w.data() + 6 * k);  // column-major = point-major
  // Without merging facets ("Q0") qhull is several times faster (docs/results.md, "Code
  // comments") and gives the same nearest facet to 1e-12 when it succeeds; on nearly
  // degenerate sets (about one in ten of random grasps) it stops with a precision error, and
  // those are run again with merged, triangulated facets ("Qt").
  if (merged_only || !RunHull(coords, k, "Q0", out) || !out.full_dimensional) {
    out = WrenchHull{};
    if (!RunHull(coords, k, "Qt", out)) {
      out.reason = "degenerate wrench hull (contacts coplanar or collinear in wrench space): " +
                   out.reason;
      return out;
    }
  }
  out.reason.clear();
  out.force_closure = out.full_dimensional && out.signed_distance > tolerance;
  out.epsilon = out.force_closure ? out.signed_distance : 0.0;
  if (!out.force_closure)
    out.reason = "the origin is not strictly inside the wrench hull (nearest facet at " +
                 std::to_string(out.signed_distance) + ")";
  return out;
}

}  // namespace stablegrasp::grasp
