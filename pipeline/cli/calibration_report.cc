// `stablegrasp calibration-report`: calibration accuracy on generated images.

#include <iostream>

#include "pipeline/calibration_eval.h"
#include "pipeline/cli/command.h"

namespace stablegrasp::cli {

Command AddCalibrationReport(CLI::App& app) {
  struct Options {
    int scenes = 20;
    uint64_t seed = 1;
  };
  auto o = std::make_shared<Options>();
  auto* report = app.add_subcommand("calibration-report",
                                    "Calibration accuracy on generated images (README numbers)");
  report->add_option("--scenes", o->scenes, "Scenes per setting")->capture_default_str();
  report->add_option("--seed", o->seed, "Random seed")->capture_default_str();
  return {report, [o] {
            std::cout << pipeline::FormatCalibrationEval(pipeline::EvaluateCalibration(
                o->scenes, o->seed, {"640x480", "1280x720"}, {1, 2, 4, 8}, {2.0}));
            std::cout << pipeline::FormatCalibrationEval(pipeline::EvaluateCalibration(
                o->scenes, o->seed, {"640x480"}, {8}, {0.0, 5.0, 10.0, 20.0}));
            return kExitOk;
          }};
}

}  // namespace stablegrasp::cli
