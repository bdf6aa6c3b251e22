#pragma once
/// @file What registration's steps charge to the work clock (core::WorkClock), in microseconds
/// of a reference machine: a budget counted in this work ends at the same step at any load. The
/// costs are per elementary operation, scaled together so that the work of the generated sets'
/// registration matches its wall time there (docs/results.md, "Deterministic budget").

namespace stablegrasp::registration {

inline constexpr double kWorkScale = 0.35;
/// A cluster point scored against a hypothesis (a nearest-sample lookup).
inline constexpr double kScorePointUs = 0.05 * kWorkScale;
/// A cluster point in one ICP step (a lookup and the normal equations).
inline constexpr double kIcpPointUs = 0.1 * kWorkScale;
/// A pixel rendered and compared in a verification.
inline constexpr double kRenderPixelUs = 0.3 * kWorkScale;
/// A point's normal estimated from its neighbours.
inline constexpr double kNormalPointUs = 2.0 * kWorkScale;
/// A point's feature histogram (FPFH), per model scale.
inline constexpr double kFeaturePointUs = 20.0 * kWorkScale;
/// One model's features aligned to a cluster's (RANSAC).
inline constexpr double kAlignmentUs = 20000 * kWorkScale;
/// A scene pair looked up in a point pair table, and a vote cast.
inline constexpr double kPairUs = 0.05 * kWorkScale;
inline constexpr double kVoteUs = 0.01 * kWorkScale;

}  // namespace stablegrasp::registration
