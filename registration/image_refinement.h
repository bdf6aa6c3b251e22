#pragma once
/// @file The refinements of a registered pose judged on the image (internal to registration/;
/// RefineOnImage and TiltDeg, public, are declared in prior_registration.h): the winner's twins
/// (turned half round, turned over) and its tilt off the resting pose, each kept when it explains
/// the depth better.

#include "registration/prior_registration.h"
#include "registration/search_context.h"

namespace stablegrasp::registration {

/// The winner's twins (p.half_turn, without a deadline, for a winner that passes the thresholds):
/// the best twin replaces `winner` when it explains the depth better by kTwinMinGain, or is added
/// to its alternatives when it nearly does.
PriorRegistration ResolveTwins(const SearchContext& s, PriorRegistration winner);

/// The winner tilted off its resting pose by up to p.max_tilt_deg, its lowest point kept on the
/// belt; the tilted pose replaces `winner` when its likelihood is higher by kTiltGain.
PriorRegistration TryTilt(const SearchContext& s, PriorRegistration winner);

}  // namespace stablegrasp::registration
