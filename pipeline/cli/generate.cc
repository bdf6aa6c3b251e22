// `stablegrasp generate`: synthetic conveyor scans in the BOP layout.

#include "pipeline/generate.h"

#include <cstdio>
#include <sstream>

#include "core/error.h"
#include "datasets/mesh_io.h"
#include "pipeline/cli/command.h"

namespace stablegrasp::cli {
namespace {

struct GenerateOptions {
  pipeline::GenerateParams params;
  std::string noise = "kinect", objects = "1-6", unit = "mm";
  std::string bin;  ///< W,D,H in m; empty: the default bin.
};

/// --bin W,D,H (m) into the pile's bin. @throws core::InputError for anything else.
void ParseBin(const std::string& text, geometry::Bin& bin) {
  std::istringstream in(text);
  double v[3];
  char comma1 = 0, comma2 = 0;
  in >> v[0] >> comma1 >> v[1] >> comma2 >> v[2];
  core::ThrowInputErrorUnless(in && comma1 == ',' && comma2 == ',' && (in >> std::ws).eof() &&
                                  v[0] > 0 && v[1] > 0 && v[2] > 0,
                              "--bin takes W,D,H in metres (inside sizes, > 0), got '" + text +
                                  "'");
  bin.width = v[0], bin.depth = v[1], bin.height = v[2];
}

void AddSceneOptions(CLI::App* generate, GenerateOptions& o) {
  pipeline::GenerateParams& gen = o.params;
  generate->add_option("--noise", o.noise, "Depth sensor model")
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
  generate
      ->add_option("--pile", gen.scene.pile,
                   "Drop N products into a bin on the belt and let them settle (physics) instead "
                   "of placing them (--objects and --clutter unused)")
      ->check(CLI::Range(1, 40));
  const geometry::Bin& bin = gen.scene.pile_physics.bin;
  std::ostringstream bin_default;
  bin_default << bin.width << "," << bin.depth << "," << bin.height;
  generate
      ->add_option("--bin", o.bin,
                   "The pile's bin: inside width (along the belt), depth and wall height, m "
                   "[" + bin_default.str() + "]")
      ->needs("--pile");
  generate->add_flag("--world-pose", gen.world_pose,
                     "Oracle, for tests of the world frame: also write the true camera pose as "
                     "BOP's cam_R_w2c/cam_t_w2c (marked as the truth in scene_cell.json)");
}

int RunGenerate(GenerateOptions& o) {
  pipeline::GenerateParams& gen = o.params;
  const auto dash = o.objects.find('-');
  try {
    gen.scene.min_objects = std::stoi(o.objects.substr(0, dash));
    gen.scene.max_objects =
        dash == std::string::npos ? gen.scene.min_objects : std::stoi(o.objects.substr(dash + 1));
  } catch (const std::exception&) {
    throw core::InputError("--objects takes N or MIN-MAX, got '" + o.objects + "'");
  }
  if (!o.bin.empty()) ParseBin(o.bin, gen.scene.pile_physics.bin);
  gen.noise.enabled = o.noise == "kinect";
  gen.unit = datasets::ParseLengthUnit(o.unit);
  ProgressBar bar("generate");
  const auto r = pipeline::GenerateDataset(gen, std::ref(bar));
  std::printf("wrote %d scenes of %d models to %s in %.1f s (%.2f scenes/s)\n", r.scenes, r.models,
              gen.out_dir.c_str(), r.seconds, r.scenes / r.seconds);
  return kExitOk;
}

}  // namespace

Command AddGenerate(CLI::App& app) {
  auto o = std::make_shared<GenerateOptions>();
  pipeline::GenerateParams& gen = o->params;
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
  generate->add_option("--unit", o->unit, "Length unit of CAD files given to --products")
      ->check(CLI::IsMember({"mm", "m"}))
      ->capture_default_str();
  generate->add_option("--objects", o->objects, "Products per scene, N or MIN-MAX (1..6 typical)")
      ->capture_default_str();
  generate
      ->add_option("--clutter", gen.scene.clutter, "0..1: share of products pushed against another")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  AddSceneOptions(generate, *o);
  return {generate, [o] { return RunGenerate(*o); }};
}

}  // namespace stablegrasp::cli
