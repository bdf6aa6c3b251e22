#include "geometry/convex_hull.h"

#include <libqhullcpp/Qhull.h>
#include <libqhullcpp/QhullError.h>
#include <libqhullcpp/QhullFacetList.h>
#include <libqhullcpp/QhullVertexSet.h>

#include <sstream>

namespace stablegrasp::geometry {

std::vector<HullFacet> ConvexHullFacets(const core::Points3& points) {
  std::vector<HullFacet> out;
  std::vector<double> coords(points.data(), points.data() + points.size());
  std::ostringstream messages;
  try {
    orgQhull::Qhull hull;
    hull.setErrorStream(&messages);
    hull.setOutputStream(&messages);
    // Pre-merge facets whose centrums lie within 1e-7 of the extent of their neighbours' planes:
    // a face that is planar in the CAD file but stored in float (a PLY in mm) must stay one
    // facet, or a resting pose on it is lost to two sliver triangles.
    const double extent = (points.rowwise().maxCoeff() - points.rowwise().minCoeff()).norm();
    std::ostringstream options;
    options << "C-" << std::max(1e-12, 1e-7 * extent);
    hull.runQhull("points", 3, static_cast<int>(points.cols()), coords.data(),
                  options.str().c_str());
    for (const orgQhull::QhullFacet& facet : hull.facetList()) {
      if (!facet.isGood()) continue;
      HullFacet f;
      const orgQhull::QhullHyperplane plane = facet.hyperplane();
      f.normal =
          Eigen::Vector3d(plane.coordinates()[0], plane.coordinates()[1], plane.coordinates()[2]);
      f.offset = plane.offset();
      for (const orgQhull::QhullVertex& v : facet.vertices()) {
        const double* c = v.point().coordinates();
        f.vertices.emplace_back(c[0], c[1], c[2]);
      }
      out.push_back(std::move(f));
    }
  } catch (const orgQhull::QhullError&) {
    return {};
  }
  return out;
}

}  // namespace stablegrasp::geometry
