#pragma once
/// @file Piles in a bin: products dropped one after another into a tote on the belt and left to
/// settle under gravity (Bullet rigid bodies), so they rest on and lean against each other and
/// the walls in poses no resting-pose table lists.

#include <vector>

#include "core/random.h"
#include "datasets/scene_data.h"
#include "geometry/model.h"

namespace stablegrasp::simulation {

struct PileParams {
  int objects{8};
  geometry::Bin bin;
  double time_step_s{1.0 / 600};  ///< The physics step.
  double max_settle_s{4};         ///< Per product dropped: the pile must come to rest in this time.
  /// At rest: no product moved more than rest_motion nor turned more than rest_turn_deg in the
  /// last rest_s (a loaded pile's contacts creep slower than that).
  double rest_motion{0.002};  ///< m.
  double rest_turn_deg{2.0};
  double rest_s{0.2};
  double friction{0.8};
  double density{1000};  ///< kg/m^3, of every product.
  /// The drop points spread over this share of the bin's floor about its centre (poured from a
  /// chute: a heap), 1 for all of it.
  double drop_spread{0.5};
  /// A product whose volume is at least this share of its convex hull's collides as the hull,
  /// another as boxes of its voxels (within a voxel of its surface); 0: every product as its hull.
  double convex_share{0.9};
};

/// Drops params.objects random products (from `models`, uniformly) one by one into the bin, each
/// from above the pile in a uniformly random orientation over a random point of the bin's floor
/// (within drop_spread of its centre),
/// and lets the pile settle after each. Collision shapes: the convex hull of a nearly convex
/// product, else its solid as boxes (2 mm voxels merged). The objects have resting_pose -1.
/// Deterministic: the same models, params and rng state give the same poses.
/// @throws core::InputError naming the product and the reason when the pile does not settle
///         (still moving after max_settle_s), a product leaves the bin, or a product is larger
///         than the bin. A heap may rise above the walls.
std::vector<datasets::SceneObject> DropPile(const std::vector<geometry::PreparedModel>& models,
                                            const PileParams& params, core::Rng& rng);

}  // namespace stablegrasp::simulation
