// `stablegrasp generate`: synthetic conveyor scans in the BOP layout.

#include "pipeline/generate.h"

#include <cstdio>

#include "core/error.h"
#include "datasets/mesh_io.h"
#include "pipeline/cli/command.h"

namespace stablegrasp::cli {
namespace {

struct GenerateOptions {
  pipeline::GenerateParams params;
  std::string noise = "kinect", objects = "1-6", unit = "mm";
};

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
