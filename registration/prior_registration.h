#pragma once
/// @file Registration of a cluster to the model library with the belt prior: each product rests on
/// a stable face, so a pose is (resting pose, x, y, yaw), searched exhaustively on a yaw grid and
/// refined by point-to-plane ICP.
///
/// RegisterWithRestingPrior runs these stages (prior_registration.cc holds the sequence, the
/// finalists and the feature fallback): the coarse search (coarse_search.h), ICP (icp.h), the
/// verification by rendering (render_verification.h), the image refinement, the winner's twins and
/// its tilt (image_refinement.h). RegisterTouching's split of a cluster is in touching.cc.

#include <optional>
#include <string>

#include "core/process.h"
#include "perception/point_cloud.h"
#include "perception/sensor_profile.h"
#include "registration/feature_registration.h"
#include "registration/model_library.h"

namespace stablegrasp::registration {

struct PriorRegistrationParams {
  double yaw_step_deg{12};  ///< Yaw grid of the coarse search (refined to a quarter step).
  /// Most probable resting poses tried per model. All of them by default: a smooth part (a blob)
  /// has dozens, and the few most probable cover only part of how it lands (docs/results.md,
  /// "Code comments").
  int max_resting_poses{64};
  /// m: a resting pose whose top differs from the cluster's (98th percentile) top by more is not
  /// tried (it cannot be the product; a partly occluded top only lowers the cluster's); 3 sigma
  /// of the sensor at the cluster's distance when that is more (a Kinect beyond about 1.3 m).
  double max_height_difference{0.008};
  /// ... but a cluster lower than the part by up to this share of its height is tried (the top of
  /// a real part may be occluded or too dark for the sensor; 0.3 changes nothing for parts under
  /// 27 mm, where max_height_difference is larger).
  double max_top_missing{0.3};
  /// A part may stand lower than the measured plane (beyond the edge of a board or mat the plane
  /// was fitted to, in a recess, on a plane fitted with an error): with a value > 0 each resting
  /// pose whose top is above the cluster's by more than max_height_difference is placed that much
  /// lower instead of on the plane, by at most this share of its height (and never by less than
  /// max_height_difference). RegisterTouching tries it (`sunk`) only for a cluster no part on the
  /// plane explains; 0 turns that off.
  double max_sink{0.1};
  /// This search places each part sunk as above instead of on the plane (RegisterTouching's
  /// second pass sets it).
  bool sunk{false};
  /// Size tolerances scale with the model: at least this share of its diameter (a 6 mm floor
  /// otherwise, for 20-60 mm parts).
  double relative_tolerance{0.03};
  int score_points{150};  ///< Cluster points used for the coarse score.
  /// m, for scores and ICP correspondences: at least this, and 2 sigma of the sensor at the
  /// cluster's distance from the camera when that is more (a Kinect beyond about 1.05 m).
  double inlier_distance{0.004};
  /// m, observed and rendered depth agree within this (`explained`): at least this, and 3 sigma
  /// at the cluster's distance when that is more.
  double depth_tolerance{0.006};
  /// Point-to-plane steps in x and y that align each coarse hypothesis before it is scored (its
  /// first placement puts the centroid of the model's camera-facing samples on the cluster's).
  int coarse_shift_iterations{1};
  int icp_iterations{25};
  /// ICP moves only x, y and the yaw, keeping the resting pose (products lie on the belt); false
  /// frees all six degrees of freedom.
  bool planar_icp{true};
  /// Degrees: after the resting-pose search the winner is refined in 6-DoF and kept when it tilts
  /// at most this far from its resting pose (and explains the depth better); 0 turns it off.
  double max_tilt_deg{8};
  /// The winner's twins, turned half round about the vertical and turned over, are tried too and
  /// the best wins when it explains the depth better (a part whose top view nearly repeats itself
  /// turned half round, or mirrored); only when there is no deadline (a time budget of 0); false:
  /// never.
  bool half_turn{true};
  /// Weight of log(resting-pose probability) added to the score when choosing among hypotheses.
  double rest_prior_weight{0.01};
  int refine_candidates{10};  ///< Hypotheses (poses) refined by ICP per model: the best yaw of
                              ///< each resting pose first, then other yaws ...
  double min_yaw_separation_deg{30};  ///< ... at least this far from one of the same rest.
  /// ... and, of any resting pose, turned at least this far (degrees) from every one kept: a smooth
  /// part's dozens of resting poses are mostly the same few views a few degrees apart, and the
  /// coarse score (distances only) ranks a blob lying upside down with them, so without this the
  /// candidates can all be one wrong view. <= 0 keeps every resting pose's best yaw.
  double min_view_separation_deg{15};
  /// Hypotheses whose coarse score is below this share of the best one (of any model) skip ICP.
  double refine_score_ratio{0.7};
  /// Kept hypotheses whose grid score is below this share of the best one (of any model) skip the
  /// local search of yaw and shift (and so ICP). Recall is insensitive to it around this value
  /// (docs/results.md, "Code comments").
  double local_search_ratio{0.7};
  double shift_step{0.004};  ///< m, finest xy shift tried around the centroid placement ...
  /// ... in this many levels from shift_step x 2^(levels-1) down, 3 x 3 each.
  int shift_levels{2};
  int icp_points{400};  ///< Cluster points each hypothesis's ICP uses (the best ones: all).
  /// The best hypotheses after ICP (of any model) that are polished on all points and then
  /// refined on the image (x, y, yaw by pattern search on VerifyByRendering's likelihood); the
  /// best of them after that wins. 0: the best after ICP wins, polished by ICP only.
  int image_refine_candidates{3};
  double min_fitness{0.8};       ///< Below this inlier share the cluster is "unknown" ...
  double min_explained{0.7};     ///< ... or the render explains less ...
  double max_contradicted{0.1};  ///< ... or contradicts more ...
  /// ... or leaves more of the cluster's pixels uncovered (right poses leave less, and a laxer
  /// bar passed a cap posed on a tilted extrusion: docs/results.md, "Code comments").
  double max_missed{0.12};
  /// m, likewise for the inlier RMSE (1.5 sigma of the sensor at the cluster's distance when that
  /// is more: a Kinect beyond about 1.05 m).
  double max_rmse{0.003};
  /// A cluster no resting pose explains is tried with 6-DoF feature alignment (RegisterByFeatures).
  bool feature_fallback{true};
  /// ... and before that with point pair features (RegisterByPointPairs): each model's strongest
  /// point_pair_hypotheses pose clusters, refined by 6-DoF ICP and verified. (localize turns it
  /// off inside RegisterTouching and tries point pairs after merging clusters instead.)
  bool point_pair_fallback{true};
  int point_pair_hypotheses{8};
  /// Its RANSAC (the inlier distance is inlier_distance above). A view shows under half of a part,
  /// so a quarter of the model's feature points within the distance is enough to keep a sample.
  FeatureAlignParams features{.min_inlier_fraction = 0.25};
  /// The depth sensor the likelihood assumes (noise sigma, lateral jitter); Kinect v1 unless set.
  perception::SensorProfile sensor;
  /// When set, the registration stops trying more hypotheses (models, refinements, parts of a
  /// touching cluster) once this time has passed, keeps the best verified so far and says so
  /// (PriorRegistration::budget_cut).
  std::optional<core::Clock::time_point> deadline{};
  /// RegisterTouching: each product's search (the whole cluster's first, then each product split
  /// off it) ends after this many ms, or at the deadline if sooner; 0: no limit.
  double max_product_ms{0};
};

/// The scan the cluster came from, for verification by rendering.
struct Observation {
  const core::DepthImage* depth{nullptr};  ///< m, the camera's depth image.
  core::CameraIntrinsics camera;
  core::Pose X_CK{core::Pose::Identity()};
  /// Optional, the segmentation's surfaces per pixel (0: none; Segmentation::segment_labels):
  /// when no k-means part of a touching cluster's rest verifies, RegisterTouching tries each
  /// surface of it, and each with a neighbour, as a product (surfaces end at depth edges and
  /// creases, where touching products meet).
  const core::Image<int32_t>* surfaces{nullptr};
};

/// Where a registration's time went, ms (RegisterTouching: all its calls, shared among the parts).
struct RegistrationTimes {
  double search{0};    ///< Resting-pose grid and local search of yaw and shift.
  double icp{0};       ///< Point-to-plane ICP of the hypotheses and the polish.
  double verify{0};    ///< Verification renders and the image refinement.
  double features{0};  ///< The FPFH fallback (features, RANSAC, ICP, verification).
  RegistrationTimes& operator+=(const RegistrationTimes& o) {
    search += o.search, icp += o.icp, verify += o.verify, features += o.features;
    return *this;
  }
};

struct PriorRegistration {
  bool found{false};
  std::string reason;  ///< Why no model fits, empty when found.
  int model{-1};       ///< Index into the library.
  int resting_pose{-1};
  core::Pose X_CO{core::Pose::Identity()};
  double fitness{0};       ///< Share of cluster points within inlier_distance of the posed model.
  double explained{0};     ///< Of the verification render (VerifyByRendering).
  double contradicted{0};  ///< Likewise.
  double missed{0};        ///< Likewise.
  /// Share of the rendered silhouette's interior not hidden by something in front (seen nearer
  /// and not the cluster's).
  double seen{1};
  double rmse{0};          ///< m, of those inliers.
  double score{0};         ///< The likelihood of the verification (Verification::likelihood).
  double runner_up_score{0};  ///< Best score of any other model (identification margin).
  bool by_features{false};    ///< Found by the 6-DoF feature fallback, not a resting pose.
  bool by_point_pairs{false};  ///< Found by the point pair fallback (RegisterByPointPairs).
  bool budget_cut{false};     ///< The time budget ended the search early.
  double tilt_deg{0};         ///< The 6-DoF refinement's tilt from the resting pose (0: none).
  bool skipped{false};        ///< Not tried: too small to be any model (localize).
  /// Other poses of the same model that explain the depth about as well (the final candidates
  /// within kAlternativeKeyGap of the winner's score, turned or moved from it): what the
  /// registration cannot rule out. A grasp planned on X_CO can be checked on each.
  std::vector<core::Pose> alternatives;
  RegistrationTimes times;
};

/// PriorRegistration::alternatives: a final candidate whose score (with its resting pose's prior)
/// is within this of the winner's ...
inline constexpr double kAlternativeKeyGap = 0.05;
/// ... and whose pose is turned by more than this (degrees) or moved by more (m) from it.
inline constexpr double kAlternativeMinTurnDeg = 3;
inline constexpr double kAlternativeMinShift = 0.0015;

/// Registers `cluster_C` (cell frame, belt at z = 0) to every library model. A pose must explain
/// the cluster (fitness), and the rendered model must agree with the observed depth (explained)
/// without being seen through (contradicted) and cover the cluster's pixels (missed). Among the
/// poses, the one with the highest likelihood score (Verification::likelihood) wins.
PriorRegistration RegisterWithRestingPrior(const perception::Cloud& cluster_C,
                                           const ModelLibrary& library,
                                           const Observation& observation,
                                           const PriorRegistrationParams& params = {});

/// Registers a cluster that may hold several touching products: the whole cluster first (on the
/// plane; then, with max_sink, standing lower than it); when no model explains it, the product that
/// explains most of its points is taken (candidates: the remaining points as a whole and their
/// top-view k-means parts, k = 2 .. max_parts, or, when none of those verifies, the observation's
/// surfaces one by one and in adjacent pairs; registered without image refinement; the winner's
/// points are registered again with it), its points are removed and the rest goes on. Returns one
/// result per product (a single not-found result when nothing fits).
std::vector<PriorRegistration> RegisterTouching(const perception::Cloud& cluster_C,
                                                const ModelLibrary& library,
                                                const Observation& observation,
                                                const PriorRegistrationParams& params = {},
                                                int max_parts = 6);

/// The first fallback for a part that does not rest on the belt in one of its resting poses:
/// every model's point pair features (ModelLibrary::point_pairs) vote over the cluster's
/// oriented points; each model's strongest pose clusters are refined by 6-DoF ICP (coarse, then
/// at the inlier distance) and verified like a resting-pose hypothesis (a pose through the belt
/// is refused); the best verified one wins.
PriorRegistration RegisterByPointPairs(const perception::Cloud& cluster_C,
                                       const ModelLibrary& library, const Observation& observation,
                                       const PriorRegistrationParams& params = {});

/// The fallback for a part that does not rest on the belt in one of its resting poses: every
/// model's FPFH features (from the library) are aligned to the cluster's by
/// SampleConsensusPrerejective, refined by 6-DoF ICP and verified like a resting-pose hypothesis;
/// the best verified one wins. Much slower per model (docs/results.md, "Code comments"), so only
/// for unexplained clusters.
PriorRegistration RegisterByFeatures(const perception::Cloud& cluster_C,
                                     const ModelLibrary& library, const Observation& observation,
                                     const PriorRegistrationParams& params = {});

/// Renders the whole posed model from the camera and compares with the observed depth: `explained`
/// is the share of rendered pixels whose observed depth agrees (within `tolerance`), `contradicted`
/// the share where the camera sees through the model (observed depth farther by more than the
/// tolerance). A pixel observed nearer that is not the cluster's is occluded by something in
/// front (a neighbour, the edge of the plane the part stands behind) and left out of both shares
/// (`occluded`); one of the cluster's own observed nearer counts as neither. Both are over the
/// silhouette's interior (a rim pixel mixes the part and what lies behind it) where the sensor
/// returned a depth (`no_return` counts the others). `missed` is the share of the
/// cluster's own pixels that the model does not cover (a model too small for the product).
struct Verification {
  double explained{0};
  double contradicted{0};
  double missed{0};
  /// How much better the posed model explains the depth than the bare belt, per pixel of the
  /// cluster, rims included. Each pixel near the model costs min(-2 log p, 9), p the sensor's
  /// likelihood of its depth: Gaussian with DepthSigma around the depth predicted at the pixel or,
  /// through the lateral jitter, at a neighbour (the model where it is seen, else the belt).
  /// Pixels not of the cluster seen nearer than every prediction are occluded by something else
  /// and cost nothing. The score is the summed cost saving over 9 x cluster pixels: 1 is
  /// unreachable (noise), a good pose scores about 0.8, a wrong one less, the bare belt 0.
  double likelihood{0};
  int rendered{0};   ///< Interior pixels the shares are over.
  int occluded{0};   ///< Interior pixels hidden by something else, left out.
  int no_return{0};  ///< Interior pixels without depth (dark, shiny, shadowed), left out.
  /// The cluster pixels the render does not cover (`missed`'s), in the order given.
  std::vector<int> missed_pixels;
};
/// m: observed and rendered depth agree within this (`explained`; about 3 sigma at 1 m).
inline constexpr double kDepthTolerance = 0.006;
Verification VerifyByRendering(const LibraryModel& model, const core::Pose& X_CO,
                               const Observation& observation,
                               const std::vector<int>& cluster_pixels,
                               double tolerance = kDepthTolerance,
                               const perception::SensorProfile& sensor = {});

/// Refines a pose in x, y and the yaw (about `centre_C`) by pattern search on the likelihood of
/// VerifyByRendering, in steps from 2 mm and 2 degrees down to a quarter millimetre and degree.
/// Depth-only ICP leaves a flat-topped part's outline loosely aligned; the silhouette settles it.
/// With `max_tilt_deg` > 0 the search also tilts the part about four horizontal axes (x, y and
/// the diagonals) through its centre, its lowest point kept at the height it had (a part leaning
/// on a neighbour or a seam still touches the belt), up to that tilt from the starting pose; the
/// yaw then turns about the part's centre too, and the steps stop at half a degree. Past
/// `deadline` it returns the best pose so far.
core::Pose RefineOnImage(const LibraryModel& model, core::Pose X_CO, const Observation& observation,
                         const std::vector<int>& cluster_pixels, const Eigen::Vector3d& centre_C,
                         const perception::SensorProfile& sensor = {},
                         std::optional<core::Clock::time_point> deadline = std::nullopt,
                         double max_tilt_deg = 0);

/// Degrees between the up axes (cell z) of two poses of one part: how far `X_CO` tilts from
/// `X0_CO`.
double TiltDeg(const core::Pose& X_CO, const core::Pose& X0_CO);

/// The sorted, unique pixel indices (y * width + x) of a cluster: the pixels its points came
/// from, or where they project when the cloud carries none.
std::vector<int> ClusterPixels(const perception::Cloud& cluster, const Observation& observation);

}  // namespace stablegrasp::registration
