#pragma once
/// @file A posed model's verdict on a cluster (internal to registration/): its fitness and RMSE
/// over the cluster's points, its verification by rendering (VerifyByRendering and ClusterPixels,
/// public, are declared in prior_registration.h and defined in render_verification.cc) and the
/// thresholds that make it `found`.

#include <vector>

#include "core/types.h"
#include "perception/point_cloud.h"
#include "registration/model_library.h"
#include "registration/prior_registration.h"

namespace stablegrasp::registration {

/// Fitness and RMSE over the whole cluster, verification by rendering, and the score of model
/// `model` (index into the library) at X_CO; `found` is not set (Decide).
PriorRegistration EvaluatePose(const perception::Cloud& cluster, const std::vector<int>& pixels,
                               const LibraryModel& m, int model, const core::Pose& X_CO,
                               const Observation& obs, const PriorRegistrationParams& p);

/// Sets `found` from the thresholds, and the reason when not.
void Decide(PriorRegistration& out, const PriorRegistrationParams& p);

}  // namespace stablegrasp::registration
