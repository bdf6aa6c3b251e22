#include "pipeline/cli/run_options.h"

#include <cstdio>
#include <iostream>

namespace stablegrasp::cli {
namespace {

void AddGraspOptions(CLI::App* cmd, pipeline::RunParams& p) {
  cmd->add_option("--calibration", p.calibration,
                  "calibration.json [default: computed from each scene's tag image]");
  cmd->add_option("--cell", p.cell_config,
                  "Cell config JSON with the robot base X_RC [default: the calibration's]");
  cmd->add_option("--fingers", p.fingers, "Fingertips: 3, 4 or 5")
      ->check(CLI::Range(3, 5))
      ->capture_default_str();
  cmd->add_option("--mu", p.mu, "Friction coefficient")->capture_default_str();
  cmd->add_option("--friction-margin", p.friction_margin,
                  "The planner's cones use mu x this (robust to pose errors)")
      ->check(CLI::Range(0.1, 1.0))
      ->capture_default_str();
  cmd->add_option("--seed", p.planner.seed, "Planner seed")->capture_default_str();
  cmd->add_option_function<std::string>(
         "--method", [&p](const std::string& m) { p.planner.method = grasp::ParseMethod(m); },
         "Grasp search: the paper's GA, exact (a short GA, then branch and bound to the "
         "proven optimum), or auto (exact with a short proof budget, the full GA as well when "
         "that gives up) [default: auto]")
      ->check(CLI::IsMember({"auto", "ga", "exact"}));
  cmd->add_option("--fingertip-radius", p.fingertip.radius, "Fingertip sphere radius, m")
      ->capture_default_str();
  cmd->add_option("--approach-distance", p.fingertip.approach_distance,
                  "m, free path a fingertip needs beyond its contact")
      ->capture_default_str();
  cmd->add_option("--neighbour-clearance", p.fingertip.neighbour_clearance,
                  "m, gap a fingertip keeps from other products at its contact and along its "
                  "path (their poses are estimates)")
      ->check(CLI::Range(0.0, 0.02))
      ->capture_default_str();
  cmd->add_option("--pick-passes", p.pick_passes,
                  "Passes over a scan: each after the first plans the products not grasped "
                  "yet with the ones grasped before taken off the belt, as the cell picks "
                  "them (1: the scan as it is only)")
      ->check(CLI::Range(1, 20))
      ->capture_default_str();
}

void AddVerificationOptions(CLI::App* cmd, pipeline::RunParams& p) {
  cmd->add_option("--pose-perturbations", p.pose_perturbations,
                  "The final verification lands the fingertips on the object moved by this many "
                  "seeded small motions; the grasp must close in each (0: off)")
      ->check(CLI::Range(0, 100))
      ->capture_default_str();
  cmd->add_option("--perturbation-deg", p.perturbation_deg,
                  "Each motion's turn about a random axis through the object, degrees")
      ->check(CLI::Range(0.0, 30.0))
      ->capture_default_str();
  cmd->add_option("--perturbation-mm", p.perturbation_mm, "Each motion's shift, mm")
      ->check(CLI::Range(0.0, 20.0))
      ->capture_default_str();
  cmd->add_option("--min-landed-epsilon", p.min_landed_epsilon,
                  "The final verification's closure where the fingertips land must reach this "
                  "epsilon (a marginal one opens under the pose's error; 0: the planner's)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_option("--max-replans", p.max_replans,
                  "A grasp the final verification turns down is planned again without the "
                  "nodes around its failing contacts, at most this many times")
      ->check(CLI::Range(0, 20))
      ->capture_default_str();
}

void AddSwitches(CLI::App* cmd, RunOptions& o) {
  cmd->add_flag("--no-figures", o.no_figures, "Skip the PNG figures");
  cmd->add_flag("--no-footprint", o.no_footprint,
                "Plan with full friction cones at every node, not narrowed by how far the "
                "normal a fingertip meets may turn there (for comparison)");
  cmd->add_flag("--pose-alternatives", o.params.check_alternatives,
                "The final verification also lands the fingertips on the product in the "
                "registration's alternative poses (those it cannot tell from the estimate) and "
                "replans unless the grasp closes in each (kept when no replan does)");
  cmd->add_flag("--no-crease-check", o.no_crease_check,
                "Plan on model nodes in concave creases too (where the fingertip sphere "
                "nearly meets the crease's second face), their cones not narrowed for it (for "
                "comparison)");
  cmd->add_option("--cache-dir", o.params.localize.cache_dir, "Model-library cache")
      ->capture_default_str();
  cmd->add_flag("--no-cache", o.no_cache, "Build the model library without the cache");
}

}  // namespace

void AddRunOptions(CLI::App* cmd, RunOptions& o) {
  AddGraspOptions(cmd, o.params);
  AddVerificationOptions(cmd, o.params);
  AddSwitches(cmd, o);
}

int RunAndSummarise(RunOptions& o, pipeline::BatchParams& batch) {
  pipeline::RunParams& p = o.params;
  p.figures = !o.no_figures;
  p.footprint = !o.no_footprint;
  p.crease_check = !o.no_crease_check;
  if (o.no_cache) p.localize.cache_dir.clear();
  ProgressBar bar("run");
  batch.progress = std::ref(bar);
  const auto r = pipeline::RunPipeline(p, batch);
  std::cout << pipeline::SummaryTable(r);
  std::printf(
      "wrote %s/scenes/*.json (grasps in O, C and R), %s/poses_bop19.csv, "
      "%s/summary.json%s\n",
      p.out_dir.c_str(), p.out_dir.c_str(), p.out_dir.c_str(),
      p.figures ? (" and " + p.out_dir + "/figures/").c_str() : "");
  // Success when every scene and every object got a grasp (the demo's too).
  return BatchExit(r.internal_errors, r.scenes_failed == 0 && r.grasped == r.objects);
}

}  // namespace stablegrasp::cli
