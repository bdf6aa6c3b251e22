#pragma once
/// @file The paper's genetic-algorithm grasp planner (section III) and its baselines.

#include <cstdint>
#include <string>
#include <vector>

#include "grasp/finger_forces.h"
#include "grasp/problem.h"
#include "grasp/wrench_hull.h"

namespace stablegrasp::grasp {

enum class Method {
  kGenetic,     ///< The paper's GA.
  kRandom,      ///< Pure random search at the same evaluation budget.
  kExhaustive,  ///< Every combination of nodes: the true optimum for small node sets.
  /// A short GA, then branch and bound from its result to the proven optimum (see exact_search.h).
  kExact,
  /// kExact with a short proof budget (auto_max_steps) and no node limit: proven where that is
  /// quick, else the full GA's result as well (the better of the two).
  kAuto,
};

/// Which force-closure criterion constrains the search (the result is always verified by the
/// 6-D wrench hull).
enum class ClosureCriterion {
  kWrench,          ///< Eq. 1: forces in the cones can balance any wrench.
  kProjectedCones,  ///< Eq. 2: projected centre of mass inside the projected cones' intersection.
};

struct PlannerParams {
  Method method{Method::kGenetic};
  ClosureCriterion criterion{ClosureCriterion::kWrench};
  uint64_t seed{1};
  int population{300};           ///< Initial random configurations (paper: 300-500).
  int offspring{100};            ///< Children per generation (crossover, then mutation).
  double crossover_rate{0.9};    ///< Probability a child mixes two parents.
  double mutation_rate{0.6};     ///< Probability a child has one contact replaced.
  double local_mutation{0.7};    ///< Share of mutations that move to a nearby node.
  int neighbours{12};            ///< Nearby nodes considered by a local mutation.
  int stall_generations{100};    ///< Stop when the best SSM has not improved for this many.
  double stall_tolerance{1e-7};  ///< m, an improvement smaller than this does not count.
  int max_generations{3000};     ///< Hard cap on generations.
  /// Configurations built as turned regular polygons of far nodes that join the GA's first
  /// population (0: random ones only).
  int seed_polygons{96};
  /// Fitness-evaluation budget; 0 means unlimited for the GA and is invalid for random search.
  /// Exhaustive search stops at the budget and reports itself incomplete.
  int64_t max_evaluations{0};
  int64_t exhaustive_limit{200'000'000};  ///< Refuse exhaustive searches larger than this.
  /// Refuse exact searches over more nodes than this (kAuto runs the GA alone there).
  int exact_limit{20000};
  /// Steps (bound_steps) the exact search takes at most, and candidates it checks at most (hand
  /// limits, closure), before it gives up the proof (then the full GA runs as well and the better
  /// result is returned, not proven).
  int64_t exact_max_steps{200'000'000};
  int64_t exact_max_tests{50'000};
  /// The same for kAuto: tens of milliseconds (README, `stablegrasp plan`).
  int64_t auto_max_steps{5'000'000};
  int64_t auto_max_tests{5'000};
  /// Smallest wrench-hull epsilon that counts as force closure for the returned grasp: below it a
  /// grasp needs over 1/min_epsilon newtons of grip per newton of disturbance (a thin sheet with
  /// tiny friction is closed only in exact arithmetic).
  double min_epsilon{1e-4};
};

/// One choice of contacts with its quality.
struct Configuration {
  std::vector<int> nodes;  ///< Node indices, counter-clockwise around the projected centre of mass.
  double ssm{0};           ///< m, signed Static Stability Margin.
  bool hand_ok{false};     ///< Within the hand's span and spacing limits.
  bool closure{false};     ///< Satisfies the search's closure criterion.
};

struct PlanResult {
  bool force_closure{false};  ///< The returned grasp passed the 6-D wrench-hull check.
  Configuration best;         ///< The paper's blue polygon.
  Configuration initial;      ///< The first random configuration (the paper's red polygon).
  WrenchHull hull;            ///< Liu's check of `best`.
  FingerForces forces;        ///< Computed when the problem's mass is > 0.
  double torque_scale{0};     ///< 1/m, as used in the wrench space.
  int64_t evaluations{0};     ///< Fitness evaluations (SSM of a configuration).
  int64_t closure_tests{0};   ///< Closure tests actually run (lazily, see evaluator.h).
  int64_t margin_tests{0};    ///< Leaders checked for the final margin (ClosedWithMargin).
  int generations{0};
  bool complete{true};                   ///< False when exhaustive search stopped at the budget.
  bool proven_optimal{false};  ///< kExhaustive complete, or kExact's bound closed.
  /// Work of kExact's or kAuto's branch and bound: candidate nodes looked at while extending
  /// partial cycles, and nodes looked at while filling cycles with interior nodes.
  int64_t bound_steps{0};
  bool fallback_ga{false};     ///< kExact or kAuto gave up its proof and ran the full GA too.
  double time_ms{0};                     ///< Wall time of PlanGrasp, final checks included.
  /// Where it went, ms: the search (GA, random or exhaustive), the branch and bound (kExact),
  /// the final wrench hull, the finger forces.
  struct Times {
    double search{0}, bound{0}, hull{0}, forces{0};
  } times;
  std::vector<double> best_ssm_history;  ///< Best feasible SSM per generation (GA).
  std::string reason;                    ///< Why the grasp is not force closure, empty otherwise.
};

/// Plans a grasp. Expected failures (no force-closure configuration) come back as
/// force_closure = false with the best configuration found and the reason.
/// @throws core::InputError for an invalid problem or parameters.
PlanResult PlanGrasp(const GraspProblem& problem, const PlannerParams& params = {});

/// A stable grasp: force closed with the centre of mass inside the fingertips' support polygon
/// (SSM > 0, as the check at the truth asks too).
bool IsStable(const PlanResult& plan);
/// For a force-closed plan that is not stable: "no stable grasp: ..." with its SSM.
std::string NoStableGraspReason(const PlanResult& plan);

/// The quality of given contacts (node indices of `problem`): signed SSM in the plane orthogonal
/// to gravity and Liu's 6-D wrench-hull check, with the problem's torque scale. For re-checking a
/// planned grasp on another pose of the object (the true one, a perturbed one).
struct ContactQuality {
  double ssm{0};
  WrenchHull hull;
  bool force_closure{false};  ///< hull.force_closure and epsilon >= min_epsilon.
};
ContactQuality EvaluateContacts(const GraspProblem& problem, const std::vector<int>& nodes,
                                double min_epsilon = 1e-4);

/// Parses "auto", "ga", "random", "exhaustive" or "exact". @throws core::InputError otherwise.
Method ParseMethod(const std::string& text);
std::string ToString(Method method);

}  // namespace stablegrasp::grasp
