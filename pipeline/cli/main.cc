// The `stablegrasp` command line. Exit codes (also in --help):
//   0 success; 1 finished without a usable result (no force-closure grasp, no reliable calibration;
//   the result is still written);
//   2 usage error; 3 unusable input (file, parameter); 4 internal error.

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>

#include "core/error.h"
#include "core/process.h"
#include "datasets/json_io.h"
#include "datasets/limits.h"
#include "datasets/products.h"
#include "perception/intrinsics_calibration.h"
#include "pipeline/calibration_eval.h"
#include "pipeline/calibration_io.h"
#include "pipeline/figures.h"
#include "pipeline/gates.h"
#include "pipeline/generate.h"
#include "pipeline/grasp_eval.h"
#include "pipeline/grasp_json.h"
#include "pipeline/localize.h"
#include "pipeline/merge.h"
#include "pipeline/paper_table.h"
#include "pipeline/plan_job.h"
#include "pipeline/report.h"
#include "pipeline/run.h"
#include "pipeline/segment.h"

namespace {

namespace sg = stablegrasp;
namespace perception = stablegrasp::perception;

constexpr int kExitOk = 0, kExitNoGrasp = 1, kExitUsage = 2, kExitInput = 3, kExitInternal = 4;
constexpr const char* kExitCodes =
    "Exit codes: 0 success; 1 finished without a usable result (no force-closure grasp, no "
    "reliable\n"
    "calibration; the result file is still written, with the reason); 2 usage error; 3 unusable "
    "input\n"
    "(missing/corrupt file, invalid parameter); 4 internal error (a dataset command finishes the\n"
    "other images first).";

/// A dataset command's exit code: 4 when an image failed by an internal error (after the other
/// images), else 0 when everything asked for was done (`complete`), else 1.
int BatchExit(int internal_errors, bool complete) {
  return internal_errors > 0 ? kExitInternal : complete ? kExitOk : kExitNoGrasp;
}

struct PlanOptions {
  std::string mesh, product, unit = "mm", nodes = "resample", method = "auto", closure = "wrench";
  std::optional<double> spacing, mass;
  double density = 1000;
  int fingers = 3, cone_edges = 8, population = 300;
  double mu = 0.5, max_span = 0.20, min_spacing = 0.005;
  std::vector<double> gravity{0, 0, -1};
  int64_t evaluations = 0;
  uint64_t seed = 1;
  std::string out, figure, wrench_figure;
  bool quiet = false;
};

int RunPlan(const PlanOptions& o) {
  if (o.mesh.empty() == o.product.empty()) {  // a usage error, like a missing option
    std::cerr
        << "error: plan needs exactly one of --mesh FILE or --product NAME (see plan --help)\n";
    return kExitUsage;
  }
  sg::pipeline::PlanJobParams params;
  params.mesh_path = o.mesh;
  params.product = o.product;
  params.unit = sg::datasets::ParseLengthUnit(o.unit);
  const double metres = sg::datasets::MetresPerUnit(params.unit);
  params.nodes.mode =
      o.nodes == "vertices" ? sg::datasets::NodeMode::kVertices : sg::datasets::NodeMode::kResample;
  // --spacing is in the mesh unit; the default is 1.5 mm whatever the unit.
  params.nodes.spacing = o.spacing ? *o.spacing * metres : 0.0015;
  params.nodes.seed = o.seed;
  params.problem.fingers = o.fingers;
  params.problem.mu = o.mu;
  params.problem.cone_edges = o.cone_edges;
  params.problem.hand.max_span = o.max_span;
  params.problem.hand.min_spacing = o.min_spacing;
  params.problem.gravity = Eigen::Vector3d(o.gravity[0], o.gravity[1], o.gravity[2]);
  params.mass = o.mass;
  params.density = o.density;
  params.planner.method = sg::grasp::ParseMethod(o.method);
  params.planner.criterion = o.closure == "eq2" ? sg::grasp::ClosureCriterion::kProjectedCones
                                                : sg::grasp::ClosureCriterion::kWrench;
  params.planner.seed = o.seed;
  params.planner.population = o.population;
  params.planner.max_evaluations = o.evaluations;
  if (params.planner.method == sg::grasp::Method::kRandom && o.evaluations == 0)
    throw sg::core::InputError("--method random needs --evaluations N");

  const sg::pipeline::PlanJobResult job = sg::pipeline::RunPlanJob(params);
  for (const auto& w : job.warnings) std::cerr << "warning: " << w << "\n";
  nlohmann::json j = sg::pipeline::GraspToJson(job.problem, job.plan, params.planner);
  j["mesh"] = {{"source", o.product.empty() ? o.mesh : "product:" + o.product},
               {"unit", o.unit},
               {"topology", job.topology.Describe()},
               {"volume", job.mass_properties.volume},
               {"center_of_mass_source", job.center_of_mass_source},
               {"node_mode", o.nodes},
               {"node_spacing", params.nodes.mode == sg::datasets::NodeMode::kResample
                                    ? nlohmann::json(params.nodes.spacing)
                                    : nlohmann::json(nullptr)}};
  j["warnings"] = job.warnings;
  // Force closed with the centre of mass outside the fingertips' support polygon (SSM <= 0) is
  // no stable grasp (what run refuses too): said so, and exit 1 like no force closure.
  const bool stable = sg::grasp::IsStable(job.plan);
  j["stable"] = stable;
  if (job.plan.force_closure && !stable) j["reason"] = sg::grasp::NoStableGraspReason(job.plan);
  if (!o.out.empty()) sg::datasets::WriteJsonFile(o.out, j);
  if (!o.figure.empty()) sg::pipeline::DrawTopView(job.problem, job.plan, o.figure);
  if (!o.wrench_figure.empty())
    sg::pipeline::DrawWrenchSpace(job.problem, job.plan, o.wrench_figure);
  if (!o.quiet && o.out != "-") {
    const auto& p = job.plan;
    std::printf("%s: %d fingers on %d nodes, method %s, seed %llu\n",
                o.product.empty() ? o.mesh.c_str() : o.product.c_str(), o.fingers,
                job.problem.nodes.size(), o.method.c_str(),
                static_cast<unsigned long long>(o.seed));
    std::printf(
        "  SSM %.3f mm (initial random %.3f mm), epsilon %.5f, force closure %s, stable %s\n",
        1e3 * p.best.ssm, 1e3 * p.initial.ssm, p.hull.epsilon, p.force_closure ? "yes" : "NO",
        stable ? "yes" : "NO");
    if (p.forces.feasible)
      std::printf("  mass %.4f kg, largest finger normal force %.3f N\n", job.problem.mass,
                  p.forces.max_normal_force);
    std::printf(
        "  %lld evaluations, %d generations, %.1f ms (search %.1f, bound %.1f, hull %.1f)%s\n",
        static_cast<long long>(p.evaluations), p.generations, p.time_ms, p.times.search,
        p.times.bound, p.times.hull,
        p.proven_optimal ? ", proven optimal"
        : p.fallback_ga  ? ", NOT proven optimal (the bound gave up; the full GA ran too)"
                         : "");
    if (!stable) std::printf("  reason: %s\n", j["reason"].get<std::string>().c_str());
    for (const auto* f : {&o.out, &o.figure, &o.wrench_figure})
      if (!f->empty()) std::printf("  wrote %s\n", f->c_str());
  }
  return stable ? kExitOk : kExitNoGrasp;
}

/// A progress bar on stderr: redrawn in place on a terminal, a line per 10 % otherwise.
class ProgressBar {
 public:
  explicit ProgressBar(std::string what)
      : what_(std::move(what)),
        tty_(isatty(STDERR_FILENO) != 0),
        start_(std::chrono::steady_clock::now()) {}
  void operator()(int done, int total) {
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const int width = 30, filled = total > 0 ? width * done / total : width;
    const int decile = total > 0 ? 10 * done / total : 10;
    if (!tty_ && decile == last_decile_ && done != total) return;
    last_decile_ = decile;
    // The rate over the images processed here: the first call, before any work, gives those
    // kept by --resume.
    if (first_done_ < 0) first_done_ = done, start_ = std::chrono::steady_clock::now();
    const double rate = secs > 0 ? (done - first_done_) / secs : 0.0;
    char eta[32] = "";
    if (done < total && rate > 0)
      std::snprintf(eta, sizeof(eta), ", ETA %.0f s", (total - done) / rate);
    std::fprintf(stderr, "%s%s [%s%s] %d/%d, %.1f/s%s%s", tty_ ? "\r" : "", what_.c_str(),
                 std::string(static_cast<size_t>(filled), '#').c_str(),
                 std::string(static_cast<size_t>(width - filled), '.').c_str(), done, total, rate,
                 eta, tty_ && done != total ? "    " : "\n");
    std::fflush(stderr);
  }

 private:
  std::string what_;
  bool tty_;
  std::chrono::steady_clock::time_point start_;
  int last_decile_{-1};
  int first_done_{-1};
};

/// What made a dataset command's outputs, for --resume and merge: the version and the command
/// line without the options that do not change the results (--out, --jobs, --resume, --shard,
/// the model cache's) and without the dataset's path (DatasetId stands for it, wherever the
/// dataset lies).
std::string Fingerprint(int argc, char** argv) {
  static const std::set<std::string> with_value = {"--out",     "--jobs",  "--shard",
                                                   "--dataset", "--scene", "--cache-dir"};
  std::string out = std::string("stablegrasp ") + STABLEGRASP_VERSION;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const std::string name = a.substr(0, a.find('='));
    if (name == "--resume" || name == "--no-cache") continue;
    if (with_value.count(name) != 0) {
      if (a.find('=') == std::string::npos) ++i;  // its value is the next word
      continue;
    }
    out += " " + a;
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  sg::core::KeepLargeBuffersInHeap();
  CLI::App app{"stablegrasp: stable, force-closed fingertip grasps for pick and place"};
  app.footer(kExitCodes);
  app.set_version_flag("--version", std::string("stablegrasp ") + STABLEGRASP_VERSION);
  app.require_subcommand(1);
  // Bounds on what the readers accept (datasets/limits.h), for every command; given before or
  // after the command's name.
  sg::datasets::ReadLimits limits;
  app.fallthrough();
  app.add_option("--max-triangles", limits.max_triangles,
                 "Largest mesh accepted, in triangles (a larger one is an input error)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--max-image-pixels", limits.max_image_pixels,
                 "Largest depth or grey image accepted, width x height (read from the PNG header "
                 "before decoding)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();

  PlanOptions o;
  auto* plan = app.add_subcommand("plan", "Plan a 3-5 finger grasp on a CAD mesh (paper's GA)");
  plan->footer(kExitCodes);
  auto* mesh_opt =
      plan->add_option("--mesh", o.mesh, "CAD file: STL, OBJ, PLY, OFF (anything Assimp reads)");
  auto* product_opt = plan->add_option("--product", o.product, "Built-in product instead of a file")
                          ->check(CLI::IsMember(sg::datasets::BuiltinProductNames()));
  mesh_opt->excludes(product_opt);
  plan->add_option("--unit", o.unit, "Length unit of the CAD file")
      ->check(CLI::IsMember({"mm", "m"}))
      ->capture_default_str();
  plan->add_option("--nodes", o.nodes, "Surface nodes: mesh vertices, or Poisson-disk resampling")
      ->check(CLI::IsMember({"vertices", "resample"}))
      ->capture_default_str();
  plan->add_option("--spacing", o.spacing,
                   "Resampling distance, in the mesh unit [default: 1.5 mm]");
  plan->add_option("--fingers", o.fingers, "Number of fingertips")
      ->check(CLI::Range(3, 5))
      ->capture_default_str();
  plan->add_option("--mu", o.mu, "Coulomb friction coefficient (> 0)")->capture_default_str();
  plan->add_option("--cone-edges", o.cone_edges, "Edges of the linearised friction cones")
      ->check(CLI::Range(3, 64))
      ->capture_default_str();
  plan->add_option("--method", o.method,
                   "Search: auto (exact with a short proof budget, the full GA as well when that "
                   "gives up), the GA, random search, exhaustive enumeration, or exact (a short "
                   "GA, then branch and bound to the proven optimum)")
      ->check(CLI::IsMember({"auto", "ga", "random", "exhaustive", "exact"}))
      ->capture_default_str();
  plan->add_option(
          "--closure", o.closure,
          "Force-closure constraint of the search: Eq. 1 wrench test, or the paper's Eq. 2")
      ->check(CLI::IsMember({"wrench", "eq2"}))
      ->capture_default_str();
  plan->add_option("--evaluations", o.evaluations,
                   "Fitness-evaluation budget (0: until the GA converges)")
      ->capture_default_str();
  plan->add_option("--population", o.population, "GA population size")->capture_default_str();
  plan->add_option("--seed", o.seed, "Random seed (node resampling and search)")
      ->capture_default_str();
  plan->add_option("--mass", o.mass, "Object mass in kg [default: volume x density]");
  plan->add_option("--density", o.density, "Density in kg/m^3, when no --mass is given")
      ->capture_default_str();
  plan->add_option("--gravity", o.gravity, "Gravity direction in the mesh frame")
      ->expected(3)
      ->capture_default_str();
  plan->add_option("--max-span", o.max_span, "Largest fingertip distance, m")
      ->capture_default_str();
  plan->add_option("--min-spacing", o.min_spacing, "Smallest fingertip distance, m")
      ->capture_default_str();
  plan->add_option("--out", o.out, "Grasp JSON to write ('-' for standard output)");
  plan->add_option("--figure", o.figure, "Top-view PNG (paper Fig. 5)");
  plan->add_option("--wrench-figure", o.wrench_figure, "Wrench-space PNG (paper Fig. 6)");
  plan->add_flag("--quiet", o.quiet, "No summary on standard output");

  uint64_t table_seed = 1;
  double table_spacing = 1.5;
  auto* table = app.add_subcommand(
      "table1", "Reproduce the shape of the paper's Table I (initial vs final SSM)");
  table->add_option("--seed", table_seed, "Random seed")->capture_default_str();
  table->add_option("--spacing", table_spacing, "Node spacing in mm")->capture_default_str();

  std::string export_name, export_out, export_unit = "mm";
  auto* product = app.add_subcommand("product", "Write a built-in product mesh to a file");
  product->add_option("--name", export_name, "Product name")
      ->required()
      ->check(CLI::IsMember(sg::datasets::BuiltinProductNames()));
  product->add_option("--out", export_out, "Output mesh (.stl, .ply, .obj, .off)")->required();
  product->add_option("--unit", export_unit, "Length unit to write")
      ->check(CLI::IsMember({"mm", "m"}))
      ->capture_default_str();

  sg::pipeline::GenerateParams gen;
  std::string noise = "kinect", objects = "1-6", gen_unit = "mm";
  auto* generate = app.add_subcommand(
      "generate", "Synthetic conveyor scans in the BOP layout (depth, grey, masks, ground truth)");
  generate->footer(kExitCodes);
  generate
      ->add_option("--out", gen.out_dir, "Dataset folder to create (must not exist or be empty)")
      ->required();
  generate->add_option("--scenes", gen.scenes, "Number of scenes")->capture_default_str();
  generate
      ->add_option("--seed", gen.seed, "Random seed: the same arguments give byte-identical files")
      ->capture_default_str();
  generate->add_option("--products", gen.products, "closures, random, all, or CAD files (mixable)")
      ->capture_default_str();
  generate->add_option("--unit", gen_unit, "Length unit of CAD files given to --products")
      ->check(CLI::IsMember({"mm", "m"}))
      ->capture_default_str();
  generate->add_option("--objects", objects, "Products per scene, N or MIN-MAX (1..6 typical)")
      ->capture_default_str();
  generate
      ->add_option("--clutter", gen.scene.clutter, "0..1: share of products pushed against another")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  generate->add_option("--noise", noise, "Depth sensor model")
      ->check(CLI::IsMember({"kinect", "none"}))
      ->capture_default_str();
  generate->add_option("--camera", gen.scene.camera, "Camera preset")
      ->check(CLI::IsMember({"640x480", "1280x720"}))
      ->capture_default_str();
  generate
      ->add_option("--camera-height", gen.scene.min_height,
                   "Lowest camera height above the belt, m")
      ->capture_default_str();
  generate
      ->add_option("--camera-height-max", gen.scene.max_height,
                   "Highest camera height above the belt, m")
      ->capture_default_str();
  generate
      ->add_option("--tilt", gen.scene.max_tilt_deg,
                   "Largest camera tilt from the vertical, degrees")
      ->check(CLI::Range(0.0, 80.0))
      ->capture_default_str();
  generate->add_flag("--distortion", gen.scene.distortion, "Add mild lens distortion");

  // board
  std::string board_png, board_json, board_pdf, board_family = "tag36h11";
  int board_rows = 2, board_cols = 4, board_first = 0;
  double board_size = 0.05, board_pitch_x = 0.14, board_pitch_y = 0.25, board_dpi = 300;
  auto* board_cmd = app.add_subcommand(
      "board", "Write a printable AprilTag board (PNG, optional PDF) and its JSON");
  board_cmd->footer(kExitCodes);
  board_cmd->add_option("--out", board_png, "Board image (PNG)")->required();
  board_cmd->add_option("--json", board_json, "Board description to write")->required();
  board_cmd->add_option("--pdf", board_pdf, "Also write a PDF at the physical size");
  board_cmd->add_option("--family", board_family, "Tag family")->capture_default_str();
  board_cmd->add_option("--rows", board_rows, "Rows of tags")->capture_default_str();
  board_cmd->add_option("--cols", board_cols, "Columns of tags")->capture_default_str();
  board_cmd->add_option("--tag-size", board_size, "Black-border square side, m")
      ->capture_default_str();
  board_cmd->add_option("--pitch-x", board_pitch_x, "Tag centre spacing along x (the belt), m")
      ->capture_default_str();
  board_cmd->add_option("--pitch-y", board_pitch_y, "Tag centre spacing along y, m")
      ->capture_default_str();
  board_cmd->add_option("--first-id", board_first, "Id of the first tag")->capture_default_str();
  board_cmd->add_option("--dpi", board_dpi, "Print resolution")->capture_default_str();

  // calibrate
  std::string cal_image, cal_board, cal_intrinsics, cal_out, cal_cell;
  perception::TagDetectorParams det_params;
  bool cal_reject_weak = false;
  auto* calibrate =
      app.add_subcommand("calibrate", "The camera's pose in the cell (X_CK) from one tag image");
  calibrate->footer(kExitCodes);
  calibrate->add_option("--image", cal_image, "Grey image of the board")->required();
  calibrate->add_option("--board", cal_board, "board.json, or a generated scene_cell.json")
      ->required();
  calibrate
      ->add_option("--intrinsics", cal_intrinsics,
                   "camera.json, BOP scene_camera.json or calibration.json")
      ->required();
  calibrate->add_option("--out", cal_out, "calibration.json to write")->required();
  calibrate->add_option("--cell", cal_cell, "Cell config JSON with the robot base X_RC (4x4)");
  calibrate
      ->add_option("--decimate", det_params.decimate,
                   "Detector quad decimation (>= 1; 0 = automatic by image size)")
      ->capture_default_str();
  calibrate
      ->add_option("--blur", det_params.blur, "Detector Gaussian blur sigma, px (< 0 = automatic)")
      ->capture_default_str();
  calibrate->add_option("--threads", det_params.threads, "Detector threads")->capture_default_str();
  calibrate
      ->add_option("--refine-edges", det_params.refine_edges,
                   "Detector edge refinement (true/false)")
      ->capture_default_str();
  calibrate
      ->add_option("--max-hamming", det_params.max_hamming,
                   "Reject detections with more corrected bits")
      ->check(CLI::Range(0, 3))
      ->capture_default_str();
  calibrate
      ->add_option("--min-decision-margin", det_params.min_decision_margin,
                   "Reject detections with a lower decision margin")
      ->capture_default_str();
  calibrate->add_flag("--reject-weak", cal_reject_weak,
                      "Strict: no corrected bits and decision margin >= 40");

  // calibrate-intrinsics
  std::vector<std::string> intr_images;
  std::string intr_board, intr_out;
  bool intr_no_distortion = false;
  auto* intrinsics_cmd =
      app.add_subcommand("calibrate-intrinsics", "Camera intrinsics from several board images");
  intrinsics_cmd->footer(kExitCodes);
  intrinsics_cmd->add_option("--images", intr_images, "Grey images of the board (3 or more)")
      ->required();
  intrinsics_cmd->add_option("--board", intr_board, "board.json or scene_cell.json")->required();
  intrinsics_cmd->add_option("--out", intr_out, "camera.json to write")->required();
  intrinsics_cmd->add_flag("--no-distortion", intr_no_distortion,
                           "Fit a pinhole model without distortion");

  // calibration-report
  int report_scenes = 20;
  uint64_t report_seed = 1;
  auto* report = app.add_subcommand("calibration-report",
                                    "Calibration accuracy on generated images (README numbers)");
  report->add_option("--scenes", report_scenes, "Scenes per setting")->capture_default_str();
  report->add_option("--seed", report_seed, "Random seed")->capture_default_str();

  // localize / evaluate / segment
  // Options of every command that walks a dataset's images.
  const std::string sensors = [] {
    std::string s;
    for (const auto& n : perception::SensorProfile::Names()) s += (s.empty() ? "" : "|") + n;
    return s;
  }();
  auto add_image_options = [&](CLI::App* cmd, std::string& split, std::string& targets,
                               sg::pipeline::CellFrameParams& frame) {
    auto* oracle = cmd->add_flag_callback(
        "--oracle-camera-pose", [&frame] { frame.source = "oracle"; },
        "Ablations only: the generator's true camera pose (= --cell-frame oracle; named in the "
        "summary)");
    cmd->add_option("--split", split, "Dataset split")->capture_default_str();
    cmd->add_option("--targets", targets,
                    "Only the images of this BOP targets file (test_targets_bop19.json)");
    cmd->add_option("--cell-frame", frame.source,
                    std::string("Where each image's cell frame comes from: ") +
                        sg::pipeline::kCellFrameSources +
                        " (auto: --calibration, else the tag image with scene_cell.json's board, "
                        "else BOP's cam_R_w2c/cam_t_w2c, else the support plane in the depth; "
                        "oracle: the generator's true pose, for ablations only)")
        ->capture_default_str()
        ->excludes(oracle);
  };
  auto add_segmenter_option = [&](CLI::App* cmd, sg::perception::SegmentationParams& seg) {
    cmd->add_flag_callback(
        "--image-cuts", [&seg] { seg.convex.image_cuts.enabled = true; },
        "Also cut segments along the grey image's edges where they continue a depth crease (two "
        "boxes face to face; off by default)");
    cmd->add_option("--segmenter", seg.method,
                    "What cuts the points above the support plane into objects: convex (surface "
                    "patches joined across convex boundaries, cut at concave ones), lccp (PCL's "
                    "supervoxels and LCCP, the baseline), crease (surfaces cut at concave creases "
                    "found pixel by pixel, the earlier method)")
        ->check(CLI::IsMember({"convex", "lccp", "crease"}))
        ->capture_default_str();
  };
  // Options of every command that localizes (localize, run).
  auto add_localize_options = [&](CLI::App* cmd, sg::pipeline::LocalizeParams& params) {
    add_segmenter_option(cmd, params.segmentation);
    cmd->add_option("--sensor", params.sensor, "Depth sensor profile (" + sensors + ")")
        ->capture_default_str();
    cmd->add_option("--time-budget-ms", params.time_budget_ms,
                    "Per image (reading it and segmentation included), shared among its "
                    "clusters (0: none)")
        ->capture_default_str();
    cmd->add_option("--max-tilt-deg", params.registration.max_tilt_deg,
                    "Largest lean from a resting pose the refinement may find (0: none)")
        ->capture_default_str();
    cmd->add_flag_callback(
        "--no-half-turn", [&params] { params.registration.half_turn = false; },
        "Do not try each winner's twins, turned half round about the vertical or turned over "
        "(for ablations)");
    cmd->add_option("--merge-gap", params.merge_gap,
                    "A cluster no model explains is registered again with each cluster this close "
                    "(m, top view), kept joined when that explains more (0: off)")
        ->check(CLI::Range(0.0, 0.05))
        ->capture_default_str();
  };
  sg::pipeline::LocalizeParams loc;
  auto* localize = app.add_subcommand(
      "localize", "Find, identify and pose the products in every image of a dataset");
  localize->footer(kExitCodes);
  localize->add_option("--dataset", loc.dataset_dir, "BOP-layout dataset")->required();
  localize->add_option("--models", loc.models_dir, "Models folder [default: DATASET/models]");
  localize->add_flag("--models-eval", loc.models_eval, "Use DATASET/models_eval (BOP) instead");
  localize->add_option("--calibration", loc.calibration,
                       "calibration.json: a fixed camera's pose in the cell");
  localize->add_option("--out", loc.out_dir, "Output folder")->required();
  add_image_options(localize, loc.split, loc.targets, loc.frame);
  add_localize_options(localize, loc);
  bool loc_no_cache = false;
  localize->add_option("--cache-dir", loc.cache_dir, "Model-library cache")->capture_default_str();
  localize->add_flag("--no-cache", loc_no_cache, "Build the model library without the cache");
  std::string eval_dataset, eval_results, eval_split = "test";
  auto* evaluate = app.add_subcommand(
      "evaluate",
      "Against ground truth: pose metrics (ADD, ADD-S, MSSD, recall, identification) where the "
      "dataset has poses and models, grasps where the results come from `run` (fingertips landed "
      "on the true scene), segmentation where it has labelled segments");
  evaluate->footer(kExitCodes);
  evaluate->add_option("--dataset", eval_dataset, "Dataset with ground truth")->required();
  evaluate->add_option("--results", eval_results, "Output folder of localize, run or segment")
      ->required();
  evaluate->add_option("--split", eval_split, "Dataset split")->capture_default_str();
  std::string eval_baseline, eval_thresholds, eval_scene_kinds;
  evaluate->add_option("--scene-kinds", eval_scene_kinds,
                       "JSON {\"kind\": [scene ids or \"first-last\" ranges]}: segmentation scores "
                       "per kind of scene [default: from the dataset's dataset_info.json]");
  evaluate->add_option("--baseline", eval_baseline,
                       "An earlier evaluation.json: exit 1 when a metric falls behind it by more "
                       "than its tolerance");
  evaluate->add_option(
      "--thresholds", eval_thresholds,
      "JSON {\"metric\": {\"min\": x, \"max\": y, \"tolerance\": t}}: exit 1 when a "
      "limit is crossed (tests/regression/thresholds.json is an example)");

  sg::pipeline::SegmentParams seg;
  auto* segment = app.add_subcommand(
      "segment", "The support plane and the segments of every image of a dataset (label PNGs)");
  segment->footer(kExitCodes);
  segment->add_option("--dataset", seg.dataset_dir, "BOP-layout dataset")->required();
  segment->add_option("--out", seg.out_dir, "Output folder")->required();
  std::string seg_calibration;
  segment->add_option("--calibration", seg_calibration,
                      "calibration.json: a fixed camera's pose in the cell");
  add_image_options(segment, seg.split, seg.targets, seg.frame);
  add_segmenter_option(segment, seg.segmentation);
  segment
      ->add_option("--mode", seg.mode,
                   "convex: one label per segment (an object: cut at depth edges and concave "
                   "boundaries, a stacked box apart); connected: touching segments together")
      ->check(CLI::IsMember({"convex", "connected"}))
      ->capture_default_str();
  std::string seg_sensor = "kinect-v1";
  segment->add_option("--sensor", seg_sensor, "Depth sensor profile for the thresholds")
      ->capture_default_str();

  // The batch options of the dataset commands (localize, segment, run).
  sg::pipeline::BatchParams batch;
  batch.jobs = 0;  // one per core
  std::string shard_text;
  auto add_batch_options = [&](CLI::App* cmd) {
    cmd->add_option("--jobs", batch.jobs,
                    "Images processed at once, sharing the models (0: one per core); the "
                    "outputs are the same whatever the number (but timings)")
        ->check(CLI::Range(0, 256))
        ->capture_default_str();
    cmd->add_flag("--resume", batch.resume,
                  "Keep the images of --out whose outputs are complete and were made by the "
                  "same command, parameters, version and dataset; process the rest");
    cmd->add_option("--shard", shard_text,
                    "i/N: only the images k with k mod N = i (by name) [default: the Slurm "
                    "array task's, from SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT]");
  };
  add_batch_options(localize);
  add_batch_options(segment);

  // run / demo
  sg::pipeline::RunParams run_params;
  bool run_no_figures = false, run_no_cache = false, run_no_footprint = false,
       run_no_crease_check = false;
  auto add_run_options = [&](CLI::App* cmd) {
    cmd->add_option("--calibration", run_params.calibration,
                    "calibration.json [default: computed from each scene's tag image]");
    cmd->add_option("--cell", run_params.cell_config,
                    "Cell config JSON with the robot base X_RC [default: the calibration's]");
    cmd->add_option("--fingers", run_params.fingers, "Fingertips: 3, 4 or 5")
        ->check(CLI::Range(3, 5))
        ->capture_default_str();
    cmd->add_option("--mu", run_params.mu, "Friction coefficient")->capture_default_str();
    cmd->add_option("--friction-margin", run_params.friction_margin,
                    "The planner's cones use mu x this (robust to pose errors)")
        ->check(CLI::Range(0.1, 1.0))
        ->capture_default_str();
    cmd->add_option("--seed", run_params.planner.seed, "Planner seed")->capture_default_str();
    cmd->add_option_function<std::string>(
           "--method",
           [&run_params](const std::string& m) {
             run_params.planner.method = sg::grasp::ParseMethod(m);
           },
           "Grasp search: the paper's GA, exact (a short GA, then branch and bound to the "
           "proven optimum), or auto (exact with a short proof budget, the full GA as well when "
           "that gives up) [default: auto]")
        ->check(CLI::IsMember({"auto", "ga", "exact"}));
    cmd->add_option("--fingertip-radius", run_params.fingertip.radius, "Fingertip sphere radius, m")
        ->capture_default_str();
    cmd->add_option("--approach-distance", run_params.fingertip.approach_distance,
                    "m, free path a fingertip needs beyond its contact")
        ->capture_default_str();
    cmd->add_option("--neighbour-clearance", run_params.fingertip.neighbour_clearance,
                    "m, gap a fingertip keeps from other products at its contact and along its "
                    "path (their poses are estimates)")
        ->check(CLI::Range(0.0, 0.02))
        ->capture_default_str();
    cmd->add_option("--pick-passes", run_params.pick_passes,
                    "Passes over a scan: each after the first plans the products not grasped "
                    "yet with the ones grasped before taken off the belt, as the cell picks "
                    "them (1: the scan as it is only)")
        ->check(CLI::Range(1, 20))
        ->capture_default_str();
    cmd->add_option("--pose-perturbations", run_params.pose_perturbations,
                    "The final verification lands the fingertips on the object moved by this many "
                    "seeded small motions; the grasp must close in each (0: off)")
        ->check(CLI::Range(0, 100))
        ->capture_default_str();
    cmd->add_option("--perturbation-deg", run_params.perturbation_deg,
                    "Each motion's turn about a random axis through the object, degrees")
        ->check(CLI::Range(0.0, 30.0))
        ->capture_default_str();
    cmd->add_option("--perturbation-mm", run_params.perturbation_mm, "Each motion's shift, mm")
        ->check(CLI::Range(0.0, 20.0))
        ->capture_default_str();
    cmd->add_option("--min-landed-epsilon", run_params.min_landed_epsilon,
                    "The final verification's closure where the fingertips land must reach this "
                    "epsilon (a marginal one opens under the pose's error; 0: the planner's)")
        ->check(CLI::Range(0.0, 1.0))
        ->capture_default_str();
    cmd->add_option("--max-replans", run_params.max_replans,
                    "A grasp the final verification turns down is planned again without the "
                    "nodes around its failing contacts, at most this many times")
        ->check(CLI::Range(0, 20))
        ->capture_default_str();
    cmd->add_flag("--no-figures", run_no_figures, "Skip the PNG figures");
    cmd->add_flag("--no-footprint", run_no_footprint,
                  "Plan with full friction cones at every node, not narrowed by how far the "
                  "normal a fingertip meets may turn there (for comparison)");
    cmd->add_flag("--pose-alternatives", run_params.check_alternatives,
                  "The final verification also lands the fingertips on the product in the "
                  "registration's alternative poses (those it cannot tell from the estimate) and "
                  "replans unless the grasp closes in each (kept when no replan does)");
    cmd->add_flag("--no-crease-check", run_no_crease_check,
                  "Plan on model nodes in concave creases too (where the fingertip sphere "
                  "nearly meets the crease's second face), their cones not narrowed for it (for "
                  "comparison)");
    cmd->add_option("--cache-dir", run_params.localize.cache_dir, "Model-library cache")
        ->capture_default_str();
    cmd->add_flag("--no-cache", run_no_cache, "Build the model library without the cache");
  };
  auto* run = app.add_subcommand(
      "run", "Scan to grasps: calibrate, localize, plan and verify every product of every scene");
  run->footer(kExitCodes);
  auto* run_dataset = run->add_option("--dataset", run_params.dataset_dir, "BOP-layout dataset");
  run->add_option("--scene", run_params.scene_dir, "One scene folder")->excludes(run_dataset);
  run->add_option("--models", run_params.models_dir,
                  "Models folder [default: DATASET/models, or SCENE/../../models]");
  run->add_option("--out", run_params.out_dir, "Output folder")->required();
  add_image_options(run, run_params.split, run_params.localize.targets, run_params.localize.frame);
  add_localize_options(run, run_params.localize);
  add_run_options(run);
  add_batch_options(run);
  std::string demo_out = "stablegrasp_demo";
  int demo_scenes = 3;
  auto* demo = app.add_subcommand(
      "demo", "The main job on a built-in dataset: generate, calibrate from tags, run, summarise");
  demo->footer(kExitCodes);
  demo->add_option("--out", demo_out, "Output folder (re-used by later demos)")
      ->capture_default_str();
  demo->add_option("--scenes", demo_scenes, "Scenes to generate")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  add_run_options(demo);
  add_localize_options(demo, run_params.localize);

  std::vector<std::string> merge_dirs;
  std::string merge_out;
  auto* merge = app.add_subcommand(
      "merge",
      "The output folders of the shards of one localize, segment or run (--shard i/N, a Slurm "
      "array) into one: scene JSONs, labels, figures, the BOP19 CSV and the summary");
  merge->footer(kExitCodes);
  merge->add_option("shards", merge_dirs, "The shards' --out folders")->required()->expected(-1);
  merge->add_option("--out", merge_out, "Merged output folder")->required();

  sg::pipeline::ReportParams report_params;
  auto* report_cmd = app.add_subcommand(
      "report",
      "One self-contained HTML page of a localize or run output: tables, latency and quality "
      "histograms, pose-error CDFs, worst cases first with their figures, a baseline's "
      "differences");
  report_cmd->footer(kExitCodes);
  report_cmd->add_option("--results", report_params.results_dir, "Output folder of localize or run")
      ->required();
  report_cmd->add_option("--baseline", report_params.baseline_dir,
                         "An earlier output folder to compare with");
  report_cmd->add_option("--out", report_params.out, "The HTML file")->required();
  report_cmd->add_option("--max-figures", report_params.max_figures, "Figures embedded at most")
      ->check(CLI::Range(0, 10000))
      ->capture_default_str();

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kExitOk : kExitUsage;
  }
  try {
    // Tests of the exit codes: a command that fails as a bug would (see pipeline/batch.cc for
    // one image of a dataset command).
    if (const char* fault = std::getenv("STABLEGRASP_TEST_INTERNAL_ERROR");
        fault != nullptr && std::string(fault) == "command")
      throw std::logic_error("injected by STABLEGRASP_TEST_INTERNAL_ERROR");
    // The dataset commands' shard and fingerprint (what made the outputs: resume and merge
    // compare it).
    if (localize->parsed() || segment->parsed() || run->parsed()) {
      if (!shard_text.empty())
        batch.shard = sg::pipeline::ParseShard(shard_text);
      else if (const auto env = sg::pipeline::ShardFromEnvironment())
        batch.shard = *env;
      const std::string dataset = localize->parsed()                ? loc.dataset_dir
                                  : segment->parsed()               ? seg.dataset_dir
                                  : !run_params.dataset_dir.empty() ? run_params.dataset_dir
                                                                    : run_params.scene_dir;
      const std::string split = localize->parsed()  ? loc.split
                                : segment->parsed() ? seg.split
                                                    : run_params.split;
      batch.fingerprint = Fingerprint(argc, argv) + " dataset " +
                          sg::pipeline::DatasetId(dataset, split, !run_params.scene_dir.empty());
    }
    sg::datasets::SetReadLimits(limits);
    if (plan->parsed()) return RunPlan(o);
    if (table->parsed()) {
      const auto rows = sg::pipeline::MakePaperTable(table_seed, 1e-3 * table_spacing);
      std::cout << sg::pipeline::FormatPaperTable(rows);
      return kExitOk;
    }
    if (generate->parsed()) {
      const auto dash = objects.find('-');
      try {
        gen.scene.min_objects = std::stoi(objects.substr(0, dash));
        gen.scene.max_objects =
            dash == std::string::npos ? gen.scene.min_objects : std::stoi(objects.substr(dash + 1));
      } catch (const std::exception&) {
        throw sg::core::InputError("--objects takes N or MIN-MAX, got '" + objects + "'");
      }
      gen.noise.enabled = noise == "kinect";
      gen.unit = sg::datasets::ParseLengthUnit(gen_unit);
      ProgressBar bar("generate");
      const auto r = sg::pipeline::GenerateDataset(gen, std::ref(bar));
      std::printf("wrote %d scenes of %d models to %s in %.1f s (%.2f scenes/s)\n", r.scenes,
                  r.models, gen.out_dir.c_str(), r.seconds, r.scenes / r.seconds);
      return kExitOk;
    }
    if (board_cmd->parsed()) {
      const auto board =
          sg::datasets::MakeTagGrid(board_rows, board_cols, board_size, board_pitch_x,
                                    board_pitch_y, board_family, board_first);
      const auto image = sg::pipeline::RenderBoardImage(board, board_dpi);
      sg::pipeline::WritePng(board_png, image);
      sg::pipeline::WriteBoard(board_json, board);
      if (!board_pdf.empty()) sg::pipeline::WritePdf(board_pdf, image, board_dpi);
      std::printf("wrote %s (%dx%d px at %.0f dpi = %.1f x %.1f mm) and %s\n", board_png.c_str(),
                  image.width, image.height, board_dpi, image.width * 25.4 / board_dpi,
                  image.height * 25.4 / board_dpi, board_json.c_str());
      return kExitOk;
    }
    if (calibrate->parsed()) {
      if (cal_reject_weak) det_params.max_hamming = 0, det_params.min_decision_margin = 40;
      const auto board = sg::pipeline::ReadBoard(cal_board);
      det_params.family = board.family;
      const auto gray = sg::pipeline::ReadGrayImage(cal_image);
      const auto camera =
          sg::pipeline::ReadIntrinsics(cal_intrinsics, Eigen::Vector2i(gray.width, gray.height));
      const std::optional<sg::core::Pose> X_RC = sg::pipeline::ReadRobotBase(cal_cell);
      const sg::perception::TagDetector detector(det_params);
      const auto detections = detector.Detect(gray);
      const auto c = sg::perception::CalibrateCell(detections, board, camera);
      nlohmann::json j = sg::pipeline::CalibrationToJson(c, X_RC);
      j["detections"] = {{"accepted", detections.tags.size()}, {"rejected", detections.rejected}};
      j["detector"] = {{"decimate", det_params.decimate},
                       {"blur", det_params.blur},
                       {"refine_edges", det_params.refine_edges},
                       {"max_hamming", det_params.max_hamming},
                       {"min_decision_margin", det_params.min_decision_margin}};
      sg::datasets::WriteJsonFile(cal_out, j);
      if (!c.solved) {
        std::printf("calibration failed: %s (wrote %s)\n", c.reason.c_str(), cal_out.c_str());
        return kExitNoGrasp;
      }
      const Eigen::Vector3d t = c.X_CK.translation();
      std::printf(
          "camera at (%.4f, %.4f, %.4f) m in the cell, %zu tags, RMS %.3f px, sigma %.2f mm%s\n",
          t.x(), t.y(), t.z(), c.tags_used.size(), c.rms_px, 1e3 * c.position_sigma.norm(),
          c.reliable ? "" : " -- UNRELIABLE");
      if (!c.reliable) std::printf("  reason: %s\n", c.reason.c_str());
      std::printf("  wrote %s\n", cal_out.c_str());
      return c.reliable ? kExitOk : kExitNoGrasp;
    }
    if (intrinsics_cmd->parsed()) {
      const auto board = sg::pipeline::ReadBoard(intr_board);
      sg::perception::TagDetectorParams p;
      p.family = board.family;
      const sg::perception::TagDetector detector(p);
      std::vector<sg::perception::TagDetections> views;
      int width = 0, height = 0;
      for (const auto& path : intr_images) {
        const auto gray = sg::pipeline::ReadGrayImage(path);
        if (width == 0) width = gray.width, height = gray.height;
        if (gray.width != width || gray.height != height)
          throw sg::core::InputError("image '" + path + "' has another size than the first image");
        views.push_back(detector.Detect(gray));
      }
      const auto r =
          sg::perception::CalibrateIntrinsics(views, board, width, height, !intr_no_distortion);
      if (!r.solved) {
        std::printf("intrinsics calibration failed: %s\n", r.reason.c_str());
        return kExitNoGrasp;
      }
      nlohmann::json j = sg::pipeline::IntrinsicsToJson(r.camera);
      j["rms_px"] = r.rms_px;
      j["views_used"] = r.views_used;
      sg::datasets::WriteJsonFile(intr_out, j);
      std::printf("fx %.2f fy %.2f cx %.2f cy %.2f, RMS %.3f px from %d views; wrote %s\n",
                  r.camera.fx, r.camera.fy, r.camera.cx, r.camera.cy, r.rms_px, r.views_used,
                  intr_out.c_str());
      return kExitOk;
    }
    if (report->parsed()) {
      std::cout << sg::pipeline::FormatCalibrationEval(sg::pipeline::EvaluateCalibration(
          report_scenes, report_seed, {"640x480", "1280x720"}, {1, 2, 4, 8}, {2.0}));
      std::cout << sg::pipeline::FormatCalibrationEval(sg::pipeline::EvaluateCalibration(
          report_scenes, report_seed, {"640x480"}, {8}, {0.0, 5.0, 10.0, 20.0}));
      return kExitOk;
    }
    if (localize->parsed()) {
      if (loc_no_cache) loc.cache_dir.clear();
      ProgressBar bar("localize");
      batch.progress = std::ref(bar);
      const auto r = sg::pipeline::LocalizeDataset(loc, batch);
      std::printf(
          "%d images (%d failed), %d clusters, %d identified and posed, %.1f s; wrote "
          "%s/poses_bop19.csv\n",
          r.scenes, r.scenes_failed, r.objects, r.objects_found, r.seconds, loc.out_dir.c_str());
      for (const auto& f : r.failures)
        std::printf("  failed %s: %s\n", f.at("image").get<std::string>().c_str(),
                    f.at("error").get<std::string>().c_str());
      return BatchExit(r.internal_errors, r.scenes_failed == 0);
    }
    if (segment->parsed()) {
      if (!seg_calibration.empty()) {
        seg.frame.calibration = sg::pipeline::ReadCalibration(seg_calibration);
        seg.frame.calibration_path = seg_calibration;
      }
      seg.segmentation.sensor = perception::SensorProfile::Named(seg_sensor);
      ProgressBar bar("segment");
      batch.progress = std::ref(bar);
      const auto r = sg::pipeline::SegmentDataset(seg, batch);
      std::printf("%d images (%d failed), %.1f s (%.1f ms per image); wrote %s/labels/\n", r.images,
                  r.failed, r.seconds, 1e3 * r.seconds / std::max(1, r.images),
                  seg.out_dir.c_str());
      for (const auto& f : r.failures)
        std::printf("  failed %s: %s\n", f.at("image").get<std::string>().c_str(),
                    f.at("error").get<std::string>().c_str());
      return BatchExit(r.internal_errors, r.failed == 0);
    }
    if (run->parsed() || demo->parsed()) {
      run_params.figures = !run_no_figures;
      run_params.footprint = !run_no_footprint;
      run_params.crease_check = !run_no_crease_check;
      if (run_no_cache) run_params.localize.cache_dir.clear();
      if (demo->parsed()) {
        namespace fs = std::filesystem;
        const fs::path root(demo_out), marker = root / ".stablegrasp-demo";
        if (fs::exists(root) && !fs::is_empty(root) && !fs::exists(marker))
          throw sg::core::InputError("'" + demo_out +
                                     "' exists and is not a demo folder: choose another --out");
        fs::remove_all(root / "dataset");
        fs::remove_all(root / "results");
        fs::create_directories(root);
        sg::datasets::WriteTextFile(
            marker.string(), "written by stablegrasp demo; removed and rewritten by the next\n");
        sg::pipeline::GenerateParams g;
        g.out_dir = (root / "dataset").string();
        g.scenes = demo_scenes;
        g.seed = 7;
        g.scene.min_objects = g.scene.max_objects = 4;
        ProgressBar gen_bar("generate");
        sg::pipeline::GenerateDataset(g, std::ref(gen_bar));
        run_params.dataset_dir = g.out_dir;
        run_params.out_dir = (root / "results").string();
      }
      ProgressBar bar("run");
      batch.progress = std::ref(bar);
      const auto r = sg::pipeline::RunPipeline(run_params, batch);
      std::cout << sg::pipeline::SummaryTable(r);
      std::printf(
          "wrote %s/scenes/*.json (grasps in O, C and R), %s/poses_bop19.csv, "
          "%s/summary.json%s\n",
          run_params.out_dir.c_str(), run_params.out_dir.c_str(), run_params.out_dir.c_str(),
          run_params.figures ? (" and " + run_params.out_dir + "/figures/").c_str() : "");
      // Success when every scene and every object got a grasp (the demo's too).
      return BatchExit(r.internal_errors, r.scenes_failed == 0 && r.grasped == r.objects);
    }
    if (report_cmd->parsed()) {
      const auto r = sg::pipeline::WriteReport(report_params);
      std::printf("wrote %s: %d images, %d objects, %d figures, %.1f kB\n",
                  report_params.out.c_str(), r.images, r.objects, r.figures, r.bytes / 1024.0);
      return kExitOk;
    }
    if (merge->parsed()) {
      const auto m = sg::pipeline::MergeShards(merge_dirs, merge_out);
      std::printf("merged %zu %s shard(s): %d images (%d failed); wrote %s\n", merge_dirs.size(),
                  m.command.c_str(), m.images, m.failed, merge_out.c_str());
      for (const auto& s : m.missing_shards) std::printf("  missing shard %s\n", s.c_str());
      if (!m.missing_images.empty())
        std::printf(
            "  %zu images of the given shards have no result (first: %s): resubmit their "
            "shards with --resume\n",
            m.missing_images.size(), m.missing_images.front().c_str());
      return BatchExit(m.internal_errors, m.complete() && m.failed == 0);
    }
    if (evaluate->parsed()) {
      namespace fs = std::filesystem;
      // Results of another dataset are refused before anything is scored.
      const fs::path results_summary = fs::path(eval_results) / "summary.json";
      if (fs::exists(results_summary)) {
        const nlohmann::json s = sg::datasets::ReadJsonFile(results_summary.string());
        const std::string fp = s.value("fingerprint", std::string());
        const size_t at = fp.rfind(" dataset ");
        if (at != std::string::npos && fp.compare(at + 9, 6, "scene-") != 0) {
          const std::string id = sg::pipeline::DatasetId(eval_dataset, eval_split);
          if (fp.substr(at + 9) != id)
            throw sg::core::InputError("'" + eval_results +
                                       "' holds results of another dataset "
                                       "than '" +
                                       eval_dataset + "' (dataset id " + fp.substr(at + 9) +
                                       ", not " + id + ")");
        }
      }
      // The gates' inputs first: a bad thresholds or baseline file fails before the work.
      nlohmann::json thresholds;
      std::optional<sg::pipeline::Metrics> baseline;
      try {
        if (!eval_thresholds.empty()) thresholds = sg::datasets::ReadJsonFile(eval_thresholds);
        sg::pipeline::CheckGates({}, thresholds, std::nullopt);  // names and rules valid
      } catch (const sg::core::InputError& e) {
        throw sg::core::InputError(std::string("--thresholds: ") + e.what());
      }
      try {
        if (!eval_baseline.empty())
          baseline = sg::pipeline::MetricsFromEvaluation(sg::datasets::ReadJsonFile(eval_baseline));
      } catch (const sg::core::InputError& e) {
        throw sg::core::InputError(std::string("--baseline: ") + e.what());
      }
      bool any = false, segmentation = false;
      if (fs::is_directory(fs::path(eval_dataset) / "models")) {
        std::cout << sg::pipeline::EvaluatePoses(eval_dataset, eval_results, eval_split).table;
        // The grasps of a `run` folder, where its fingertips land on the true scene.
        std::cout << sg::pipeline::EvaluateGrasps(eval_dataset, eval_results, eval_split).table;
        any = true;
      }
      if (fs::is_directory(fs::path(eval_results) / "labels")) {
        const auto s = sg::pipeline::EvaluateSegmentation(eval_dataset, eval_results, eval_split,
                                                           eval_scene_kinds);
        if (s.images > 0 || s.missing > 0) std::cout << s.table, any = segmentation = true;
      }
      if (!any)
        throw sg::core::InputError("nothing to evaluate: '" + eval_dataset +
                                   "' has no models/ for poses and '" + eval_results +
                                   "' no labels/ to score against labelled segments");
      // Flat metrics (latency percentiles, SSM and epsilon distributions among them) and the
      // gates, into evaluation.json.
      const sg::pipeline::Metrics metrics =
          sg::pipeline::CollectMetrics(eval_results, segmentation);
      const sg::pipeline::GateReport gates =
          sg::pipeline::CheckGates(metrics, thresholds, baseline);
      const fs::path file = fs::path(eval_results) / "evaluation.json";
      nlohmann::json ev =
          fs::exists(file) ? sg::datasets::ReadJsonFile(file.string()) : nlohmann::json::object();
      ev["metrics"] = metrics;
      ev["gates"] = gates.ToJson();
      sg::datasets::WriteJsonFile(file.string(), ev);
      auto metric = [&](const char* name) {
        const auto it = metrics.find(name);
        return it == metrics.end() ? std::string("-") : std::to_string(it->second).substr(0, 7);
      };
      std::printf("latency per image (ms): total p50 %s, p90 %s, p99 %s; %zu metrics in %s\n",
                  metric("latency.total.p50").c_str(), metric("latency.total.p90").c_str(),
                  metric("latency.total.p99").c_str(), metrics.size(), file.string().c_str());
      if (!gates.gates.empty()) std::cout << gates.Table();
      return gates.passed() ? kExitOk : kExitNoGrasp;
    }
    if (product->parsed()) {
      sg::datasets::SaveMesh(export_out, sg::datasets::MakeBuiltinProduct(export_name),
                             sg::datasets::ParseLengthUnit(export_unit));
      std::cout << "wrote " << export_out << "\n";
      return kExitOk;
    }
  } catch (const sg::core::InputError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitInput;
  } catch (const std::exception& e) {
    std::cerr << "internal error: " << e.what() << "\n";
    return kExitInternal;
  }
  return kExitUsage;
}
