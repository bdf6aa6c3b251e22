#include "registration/image_refinement.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include "core/process.h"
#include "registration/icp.h"
#include "registration/render_verification.h"

namespace stablegrasp::registration {

double TiltDeg(const core::Pose& X, const core::Pose& X0) {
  const Eigen::Vector3d up = (X.linear() * X0.linear().transpose()).col(2);
  return std::acos(std::clamp(up.z(), -1.0, 1.0)) * 180 / std::numbers::pi;
}

core::Pose RefineOnImage(const LibraryModel& m, core::Pose X, const Observation& obs,
                         const std::vector<int>& pixels, const Eigen::Vector3d& centre,
                         const perception::SensorProfile& sensor,
                         std::optional<core::Clock::time_point> deadline, double max_tilt_deg) {
  double best = VerifyByRendering(m, X, obs, pixels, kDepthTolerance, sensor).likelihood;
  const bool tilt = max_tilt_deg > 0;
  const core::Pose X0 = X;
  const Eigen::Vector3d centre_O = m.samples.positions.rowwise().mean();
  const double bottom = tilt ? LowestZ(m, X) : 0;
  // Moves: shifts in x and y, the yaw and, with tilts, turns about four horizontal axes through
  // the part's centre (with the yaw about that centre too).
  std::vector<Eigen::Vector3d> axes{Eigen::Vector3d::UnitZ()};
  if (tilt)
    axes.insert(axes.end(),
                {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(),
                 Eigen::Vector3d(1, 1, 0).normalized(), Eigen::Vector3d(1, -1, 0).normalized()});
  const int directions = 4 + 2 * static_cast<int>(axes.size());
  const int levels = tilt ? 3 : 4;
  double step = 0.002 * SizeScale(m), angle = 2 * std::numbers::pi / 180;
  for (int level = 0; level < levels; ++level, step /= 2, angle /= 2) {
    bool improved = true;
    for (int round = 0; improved && round < 6; ++round) {
      improved = false;
      for (int d = 0; d < directions; ++d) {
        if (core::Past(deadline)) return X;  // the best so far (a large part's render is slow)
        const double sign = d % 2 == 0 ? 1 : -1;
        core::Pose dX = core::Pose::Identity();
        if (d < 2) {
          dX.translation().x() = sign * step;
        } else if (d < 4) {
          dX.translation().y() = sign * step;
        } else {
          const Eigen::Vector3d c = tilt ? Eigen::Vector3d(X * centre_O) : centre;
          dX = TurnAbout(c, axes[static_cast<size_t>((d - 4) / 2)], sign * angle);
        }
        core::Pose Y = dX * X;
        if (tilt && d >= 4) {
          if (TiltDeg(Y, X0) > max_tilt_deg) continue;
          Y.translation().z() += bottom - LowestZ(m, Y);
        }
        const double l = VerifyByRendering(m, Y, obs, pixels, kDepthTolerance, sensor).likelihood;
        if (l > best) best = l, X = Y, improved = true;
      }
    }
  }
  return X;
}

namespace {

/// The winner's twins (ResolveTwins): turned over about horizontal axes this far apart
/// (degrees) ...
constexpr int kTwinAxisStepDeg = 15;
/// ... and the best twin's start: yaws within +- this (degrees) of it in these steps, each with a
/// 3 x 3 grid of shifts of this step (m): 81 renders ...
constexpr int kTwinYawSpanDeg = 8;
constexpr int kTwinYawStepDeg = 2;
constexpr double kTwinShiftStep = 0.0015;
/// ... and it wins when its likelihood is at least this much above the winner's.
constexpr double kTwinMinGain = 0.01;

/// A tilted pose replaces the resting one only when its likelihood is higher by this much (noise
/// alone moves the optimum by a fraction of a degree and the score by less).
constexpr double kTiltGain = 0.005;
/// The tilt is searched only for a resting-pose winner with at least this share of min_fitness
/// and at most this multiple of max_contradicted.
constexpr double kTiltMinFitnessShare = 0.9;
constexpr double kTiltMaxContradictedFactor = 3;

/// The resting pose of `m` whose face looks most nearly down (cell -z) in X_CO.
int NearestRest(const LibraryModel& m, const core::Pose& X_CO) {
  const Eigen::Vector3d down_O = X_CO.linear().transpose() * Eigen::Vector3d(0, 0, -1);
  int best = -1;
  double best_dot = -2;
  for (size_t i = 0; i < m.resting_poses.size(); ++i)
    if (const double d = m.resting_poses[i].normal_O.dot(down_O); d > best_dot)
      best_dot = d, best = static_cast<int>(i);
  return best;
}

/// About the vertical through c_C by `deg`, then shifted by `shift`.
core::Pose Turned(const Eigen::Vector3d& c_C, double deg, const Eigen::Vector3d& shift) {
  core::Pose turn = TurnAbout(c_C, Eigen::Vector3d::UnitZ(), deg * std::numbers::pi / 180);
  turn.translation() += shift;
  return turn;
}

/// The likelihood of model `m` at X_CO (VerifyByRendering with p's tolerance and sensor).
double Likelihood(const SearchContext& s, const LibraryModel& m, const core::Pose& X_CO) {
  return VerifyByRendering(m, X_CO, s.obs, s.cluster.pixels, s.p.depth_tolerance, s.p.sensor)
      .likelihood;
}

/// The twin of the winner at X_CO that explains the depth best, aligned by ICP.
core::Pose BestTwin(const SearchContext& s, const LibraryModel& m, const core::Pose& X_CO) {
  const Eigen::Vector3d mean_O = m.samples.positions.rowwise().mean();
  // The twins: the winner turned half round about the vertical through its centroid, and turned
  // over (half round about a horizontal axis through it, every kTwinAxisStepDeg, its lowest
  // point kept where the winner's is: an extrusion lying on its other face shows its outline
  // mirrored, and a mirrored outline can nearly repeat the true one; the truth was such a twin
  // on tuned touching seeds: docs/results.md, "Code comments"). Each is aligned by ICP
  // to the winner's own samples (the part's best match to itself there: the centre an outline
  // nearly repeats about is not its centroid), and the one that explains the depth best goes
  // on to a grid of yaws and shifts about its centroid.
  const core::Points3 own =
      X_CO * m.samples.positions(Eigen::all, EvenShare(static_cast<int>(m.samples.positions.cols()),
                                                       s.p.icp_points));
  const Eigen::Vector3d c0_C = X_CO * mean_O;
  const double low = own.row(2).minCoeff();
  std::vector<core::Pose> starts{Turned(c0_C, 180, Eigen::Vector3d::Zero()) * X_CO};
  for (int axis = 0; axis < 180; axis += kTwinAxisStepDeg) {
    const double a = axis * std::numbers::pi / 180;
    core::Pose X =
        TurnAbout(c0_C, Eigen::Vector3d(std::cos(a), std::sin(a), 0), std::numbers::pi) * X_CO;
    X.translation().z() += low - LowestZ(m, X);
    starts.push_back(X);
  }
  core::Pose twin = X_CO;
  double twin_score = -std::numeric_limits<double>::infinity();
  for (const core::Pose& X0 : starts) {
    const core::Pose X = s.TimedIcp(own, m, X0, true);
    const double score = Likelihood(s, m, X);
    if (score > twin_score) twin_score = score, twin = X;
  }
  return twin;
}

/// The twin's start: the best of a small grid of yaws and shifts about its centroid (the twin's
/// spikes are a few degrees and millimetres off).
core::Pose TwinStart(const SearchContext& s, const LibraryModel& m, const core::Pose& twin) {
  const Eigen::Vector3d mean_O = m.samples.positions.rowwise().mean();
  const Eigen::Vector3d c_C = twin * mean_O;
  core::Pose start = twin;
  double start_score = -std::numeric_limits<double>::infinity();
  for (int dyaw = -kTwinYawSpanDeg; dyaw <= kTwinYawSpanDeg; dyaw += kTwinYawStepDeg)
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy) {
        const core::Pose X = Turned(c_C, dyaw, kTwinShiftStep * Eigen::Vector3d(dx, dy, 0)) * twin;
        const double score = Likelihood(s, m, X);
        if (score > start_score) start_score = score, start = X;
      }
  return start;
}

/// Whether X_CO is turned from the winner and from each of its alternatives.
bool Distinct(const core::Pose& X_CO, const PriorRegistration& winner) {
  bool distinct = Turn(X_CO, winner.X_CO) * 180 / std::numbers::pi > kAlternativeMinTurnDeg;
  for (const core::Pose& a : winner.alternatives)
    distinct = distinct && Turn(X_CO, a) * 180 / std::numbers::pi > kAlternativeMinTurnDeg;
  return distinct;
}

}  // namespace

// The winner's twins: a part whose top view nearly repeats itself turned half round (an outline
// of six spikes, a bracket) or turned over (a mirrored outline) is placed by the grid and the
// local search in whichever basin the coarse score liked, and ICP cannot turn a flat top by 180
// degrees. The best twin (BestTwin), on a small grid of yaws and shifts round it (the twin's
// spikes are a few degrees and millimetres off), is refined like a finalist; it wins when it
// explains the depth better by kTwinMinGain (a smaller gain turned a part over wrongly on a
// tuned seed), and is an alternative when it nearly does.
// Only for a winner that passes the thresholds itself: the cluster may hold more than one
// product, which the split (RegisterTouching) handles, and a twin that passes them there is a
// product's pose fitted across two. And without a deadline only: under a time budget its renders
// and refinement per product cut the other clusters' searches and it lost more than it mended
// (docs/results.md).
PriorRegistration ResolveTwins(const SearchContext& s, PriorRegistration out) {
  const PriorRegistrationParams& p = s.p;
  PriorRegistration winner = out;
  Decide(winner, p);
  if (!(p.half_turn && !p.deadline && winner.found)) return out;
  const LibraryModel& m = s.library.model(out.model);
  const auto twin_start = core::Clock::now();
  const core::Pose start = TwinStart(s, m, BestTwin(s, m, out.X_CO));
  s.times.verify += core::MillisecondsSince(twin_start);
  core::Pose X = s.TimedIcp(s.cluster.icp_points, m, start, p.planar_icp);
  if (p.image_refine_candidates > 0) {
    const auto refine_start = core::Clock::now();
    X = RefineOnImage(m, X, s.obs, s.cluster.pixels, s.cluster.centroid_C, p.sensor, p.deadline);
    s.times.verify += core::MillisecondsSince(refine_start);
  }
  PriorRegistration e = s.Evaluate(out.model, X);
  Decide(e, p);
  const bool distinct = Distinct(e.X_CO, out);
  if (e.found && distinct && e.score > out.score + kTwinMinGain) {
    e.resting_pose = NearestRest(m, e.X_CO);  // a twin turned over lies on another face
    e.alternatives = std::move(out.alternatives);
    e.alternatives.push_back(out.X_CO);
    s.Record(e);
    return e;
  }
  if (e.found && distinct && e.score >= out.score - kAlternativeKeyGap)
    out.alternatives.push_back(e.X_CO);
  return out;
}

// A real part leans a few degrees (on a neighbour, a seam) and a measured plane has an error:
// the winner is tilted with its lowest point kept on the belt, and the tilted pose is kept when
// its tilt from the resting pose stays within max_tilt_deg and the likelihood improves.
// Only a winner near acceptance is tried: a lean moves a part's points by a few millimetres,
// it does not rescue a pose that leaves most of them unexplained (a touching cluster taken
// whole, an unknown product), and the search costs a hundred renders.
PriorRegistration TryTilt(const SearchContext& s, PriorRegistration out) {
  const PriorRegistrationParams& p = s.p;
  const bool near = out.fitness >= kTiltMinFitnessShare * p.min_fitness &&
                    out.contradicted <= kTiltMaxContradictedFactor * p.max_contradicted;
  if (!(p.max_tilt_deg > 0 && out.model >= 0 && near && !core::Past(p.deadline))) return out;
  const LibraryModel& m = s.library.model(out.model);
  const auto refine_start = core::Clock::now();
  // Point-to-plane ICP on the camera-facing samples tilts it most of the way (kept unless it
  // tilts too far: a lying round part rolls freely about its axis), the image settles it.
  core::Pose Xi = Icp(s.cluster.polish_points, m, out.X_CO,
                      {.max_distance = p.inlier_distance,
                       .iterations = p.icp_iterations,
                       .planar = false,
                       .on_belt = true,
                       .camera_C = s.obs.X_CK.translation(),
                       .deadline = p.deadline})
                      .X_CO;
  if (TiltDeg(Xi, out.X_CO) > p.max_tilt_deg) Xi = out.X_CO;
  const core::Pose X6 = RefineOnImage(m, Xi, s.obs, s.cluster.pixels, s.cluster.centroid_C,
                                      p.sensor, p.deadline, p.max_tilt_deg);
  s.times.verify += core::MillisecondsSince(refine_start);
  const double tilt = TiltDeg(X6, out.X_CO);
  if (!(tilt > 0 && tilt <= p.max_tilt_deg)) return out;
  PriorRegistration e = s.Evaluate(out.model, X6);
  if (!(e.score > out.score + kTiltGain)) return out;
  e.resting_pose = out.resting_pose;
  e.tilt_deg = tilt;
  e.alternatives = std::move(out.alternatives);
  s.Record(e);
  return e;
}

}  // namespace stablegrasp::registration
