#pragma once
/// @file Point pair features (Drost et al. 2010): 6-DoF pose hypotheses of a model in a scene's
/// oriented points by voting, without a segmentation or a resting pose. A model is trained once
/// (every pair of its thinned samples hashed by distance and three angles); matching pairs each
/// sampled scene reference point with its neighbours, votes over (model point, rotation about the
/// normal), and clusters the references' winning poses.

#include <cstdint>
#include <unordered_map>
#include <vector>

#include "core/types.h"

namespace stablegrasp::registration {

struct PpfParams {
  double sampling{0.05};       ///< Of the model's diameter: the spacing of model and scene points.
  double distance_step{0.05};  ///< Of the diameter: the quantum of a pair's distance.
  int angle_bins{30};          ///< Quanta of pi for the pair's three angles (and of 2 pi for alpha).
  int reference_stride{5};     ///< Every k-th (thinned) scene point is a reference point.
  int max_poses{12};           ///< Pose clusters returned, most votes first.
  double cluster_angle_deg{15};   ///< Poses this close in rotation ...
  double cluster_distance{0.1};   ///< ... and in translation (of the diameter) are one cluster.
};

/// One pose hypothesis: the model's pose in the scene's frame and the votes behind it.
struct PpfPose {
  core::Pose X_SM{core::Pose::Identity()};
  double votes{0};
};

/// Oriented points thinned to the first of each cube of side `step` (in their order).
core::SurfaceNodes ThinNodes(const core::SurfaceNodes& nodes, double step);

class PpfModel {
 public:
  /// `samples_O`: the model's surface samples and outward normals (object frame, m).
  PpfModel(const core::SurfaceNodes& samples_O, double diameter, const PpfParams& params = {});
  /// Pose hypotheses of the model among `scene` (oriented points, outward normals, any frame;
  /// thinned here at the model's sampling), most votes first.
  std::vector<PpfPose> Match(const core::SurfaceNodes& scene) const;
  int points() const { return model_.size(); }
  const PpfParams& params() const { return params_; }

 private:
  struct Entry {
    int point;     ///< The pair's first model point.
    float theta;   ///< The second point's angle about the first's normal (aligned frame).
  };
  PpfParams params_;
  double diameter_;
  core::SurfaceNodes model_;
  std::unordered_map<uint32_t, std::vector<Entry>> table_;
};

}  // namespace stablegrasp::registration
