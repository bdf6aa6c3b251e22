#include "grasp/wrench_hull.h"

#include <libqhullcpp/Qhull.h>
#include <libqhullcpp/QhullError.h>
#include <libqhullcpp/QhullFacetList.h>

#include <algorithm>
#include <limits>
#include <sstream>
#include <vector>

namespace stablegrasp::grasp {

WrenchHull AnalyzeWrenchHull(const Wrenches& w, double tolerance) {
  WrenchHull out;
  const int k = static_cast<int>(w.cols());
  if (k < 7) {
    out.reason = "fewer than 7 primitive wrenches cannot enclose the origin in 6-D";
    return out;
  }
  std::vector<double> coords(w.data(), w.data() + 6 * k);  // column-major = point-major
  std::ostringstream messages;
  try {
    orgQhull::Qhull qhull;
    qhull.setErrorStream(&messages);
    qhull.setOutputStream(&messages);
    qhull.runQhull("wrenches", 6, k, coords.data(), "Qt");
    double nearest = std::numeric_limits<double>::infinity();
    for (const orgQhull::QhullFacet& facet : qhull.facetList()) {
      if (!facet.isGood()) continue;
      // Inside points satisfy normal . x + offset < 0, so the origin is at distance -offset.
      nearest = std::min(nearest, -facet.hyperplane().offset());
      ++out.facets;
    }
    out.full_dimensional = out.facets > 0;
    out.signed_distance = nearest;
  } catch (const orgQhull::QhullError& e) {
    std::string what = e.what();
    what = what.substr(0, what.find('\n'));
    out.reason = "degenerate wrench hull (contacts coplanar or collinear in wrench space): " + what;
    return out;
  }
  out.force_closure = out.full_dimensional && out.signed_distance > tolerance;
  out.epsilon = out.force_closure ? out.signed_distance : 0.0;
  if (!out.force_closure)
    out.reason = "the origin is not strictly inside the wrench hull (nearest facet at " +
                 std::to_string(out.signed_distance) + ")";
  return out;
}

}  // namespace stablegrasp::grasp
