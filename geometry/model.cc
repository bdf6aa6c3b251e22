#include "geometry/model.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "geometry/mass_properties.h"

namespace stablegrasp::geometry {
namespace {

std::vector<RestingPose> MergeSymmetricRests(const std::vector<RestingPose>& rests,
                                             const Symmetry& sym) {
  auto same = [&](const RestingPose& a, const RestingPose& b) {
    if (std::abs(a.height - b.height) > 1e-6) return false;
    if (sym.continuous_z) return std::abs(a.normal_O.z() - b.normal_O.z()) < 1e-4;
    for (const auto& T : sym.discrete)
      if ((T.topLeftCorner<3, 3>() * a.normal_O - b.normal_O).norm() < 1e-4) return true;
    return false;
  };
  std::vector<RestingPose> out;
  for (const auto& r : rests) {
    auto it =
        std::find_if(out.begin(), out.end(), [&](const RestingPose& q) { return same(q, r); });
    if (it == out.end())
      out.push_back(r);
    else
      it->probability += r.probability;
  }
  std::sort(out.begin(), out.end(),
            [](const auto& a, const auto& b) { return a.probability > b.probability; });
  return out;
}

}  // namespace

PreparedModel PrepareModel(ProductModel model) {
  PreparedModel p;
  p.center_of_mass = ComputeMassProperties(model.mesh).center_of_mass;
  p.resting_poses =
      MergeSymmetricRests(ComputeRestingPoses(model.mesh, p.center_of_mass), model.symmetry);
  core::ThrowInputErrorUnless(!p.resting_poses.empty(),
                              "model '" + model.name + "' has no stable resting pose");
  p.model = std::move(model);
  return p;
}

}  // namespace stablegrasp::geometry
