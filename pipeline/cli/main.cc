// The `stablegrasp` command line: each command's options and its run are in the file named after
// it (pipeline/cli/*.cc); this file only wires them together, with the options every command
// takes (the readers' limits), and turns errors into exit codes (command.h).

#include <CLI/CLI.hpp>
#include <cstdlib>
#include <iostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/process.h"
#include "datasets/limits.h"
#include "pipeline/cli/command.h"

namespace {

namespace sg = stablegrasp;
namespace cli = stablegrasp::cli;

/// Bounds on what the readers accept (datasets/limits.h), for every command; given before or
/// after the command's name.
void AddLimitOptions(CLI::App& app, sg::datasets::ReadLimits& limits) {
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
}

/// Every command, in the order --help lists them.
std::vector<cli::Command> AddCommands(CLI::App& app, const cli::Invocation& invocation) {
  return {cli::AddPlan(app),
          cli::AddTable1(app),
          cli::AddProduct(app),
          cli::AddGenerate(app),
          cli::AddBoard(app),
          cli::AddCalibrate(app),
          cli::AddCalibrateIntrinsics(app),
          cli::AddCalibrationReport(app),
          cli::AddLocalize(app, invocation),
          cli::AddEvaluate(app),
          cli::AddSegment(app, invocation),
          cli::AddRun(app, invocation),
          cli::AddDemo(app),
          cli::AddMerge(app),
          cli::AddReport(app)};
}

/// Runs the parsed command; an input error is exit 3, any other exception exit 4.
int RunParsed(const std::vector<cli::Command>& commands, const sg::datasets::ReadLimits& limits) {
  try {
    // Tests of the exit codes: a command that fails as a bug would (see pipeline/batch.cc for
    // one image of a dataset command).
    if (const char* fault = std::getenv("STABLEGRASP_TEST_INTERNAL_ERROR");
        fault != nullptr && std::string(fault) == "command")
      throw std::logic_error("injected by STABLEGRASP_TEST_INTERNAL_ERROR");
    sg::datasets::SetReadLimits(limits);
    for (const cli::Command& c : commands)
      if (c.app->parsed()) return c.run();
  } catch (const sg::core::InputError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return cli::kExitInput;
  } catch (const std::exception& e) {
    std::cerr << "internal error: " << e.what() << "\n";
    return cli::kExitInternal;
  }
  return cli::kExitUsage;
}

}  // namespace

int main(int argc, char** argv) {
  sg::core::KeepLargeBuffersInHeap();
  CLI::App app{"stablegrasp: stable, force-closed fingertip grasps for pick and place"};
  app.footer(cli::kExitCodes);
  app.set_version_flag("--version", std::string("stablegrasp ") + STABLEGRASP_VERSION);
  app.require_subcommand(1);
  sg::datasets::ReadLimits limits;
  AddLimitOptions(app, limits);
  const std::vector<cli::Command> commands = AddCommands(app, {argc, argv});
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? cli::kExitOk : cli::kExitUsage;
  }
  return RunParsed(commands, limits);
}
