#include "grasp/problem.h"

#include <cmath>
#include <sstream>

#include "core/error.h"

namespace stablegrasp::grasp {

void ValidateProblem(const GraspProblem& p) {
  using core::ThrowInputErrorUnless;
  auto str = [](double v) {
    std::ostringstream s;
    s << v;
    return s.str();
  };
  ThrowInputErrorUnless(p.fingers >= 3 && p.fingers <= 5,
                        "fingers must be 3, 4 or 5, got " + std::to_string(p.fingers));
  ThrowInputErrorUnless(std::isfinite(p.mu) && p.mu > 0,
                        "friction coefficient mu must be > 0, got " + str(p.mu));
  ThrowInputErrorUnless(p.cone_edges >= 3 && p.cone_edges <= 64,
                        "cone edges must be in 3..64, got " + std::to_string(p.cone_edges));
  ThrowInputErrorUnless(p.nodes.size() >= p.fingers,
                        "the object has " + std::to_string(p.nodes.size()) +
                            " surface nodes, fewer than " + std::to_string(p.fingers) + " fingers");
  ThrowInputErrorUnless(p.nodes.normals.cols() == p.nodes.positions.cols(),
                        "surface nodes need one normal per position");
  ThrowInputErrorUnless(p.nodes.positions.allFinite() && p.nodes.normals.allFinite(),
                        "surface nodes contain NaN or infinite coordinates");
  ThrowInputErrorUnless(p.center_of_mass.allFinite(), "the centre of mass is not finite");
  ThrowInputErrorUnless(p.node_mu.empty() || static_cast<int>(p.node_mu.size()) == p.nodes.size(),
                        "per-node friction needs one value per node");
  for (const double m : p.node_mu)
    ThrowInputErrorUnless(std::isfinite(m) && m > 0 && m <= p.mu,
                          "per-node friction must be in (0, mu], got " + str(m));
  ThrowInputErrorUnless(p.gravity.allFinite() && p.gravity.norm() > 0,
                        "the gravity direction must be non-zero");
  ThrowInputErrorUnless(
      p.hand.min_spacing >= 0 && p.hand.max_span > 0 && p.hand.max_span > p.hand.min_spacing,
      "hand limits need 0 <= min spacing < max span, got " + str(p.hand.min_spacing) + " and " +
          str(p.hand.max_span));
  ThrowInputErrorUnless(p.hand.fingertip_radius >= 0 && p.hand.approach_distance >= 0 &&
                            (p.hand.fingertip_radius == 0 || p.hand.approach_distance > 0),
                        "a fingertip radius needs an approach distance > 0");
  ThrowInputErrorUnless(std::isfinite(p.torque_scale) && p.torque_scale >= 0,
                        "torque scale must be >= 0");
  ThrowInputErrorUnless(std::isfinite(p.mass) && p.mass >= 0,
                        "mass must be >= 0, got " + str(p.mass));
}

double ResolveTorqueScale(const GraspProblem& p) {
  if (p.torque_scale > 0) return p.torque_scale;
  const double radius =
      (p.nodes.positions.colwise() - p.center_of_mass).colwise().norm().maxCoeff();
  return radius > 0 ? 1.0 / radius : 1.0;
}

}  // namespace stablegrasp::grasp
