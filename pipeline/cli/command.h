#pragma once
/// @file What every `stablegrasp` command shares: the exit codes, the Command each command's file
/// adds to the application (its options and what runs it) and the progress bar. main.cc only
/// wires the commands together; dataset_options.h has the options of the dataset commands.

#include <CLI/CLI.hpp>
#include <chrono>
#include <functional>
#include <string>
#include <vector>

namespace stablegrasp::cli {

constexpr int kExitOk = 0, kExitNoGrasp = 1, kExitUsage = 2, kExitInput = 3, kExitInternal = 4;
/// The exit codes as every command's --help prints them.
extern const char* const kExitCodes;

/// A dataset command's exit code: 4 when an image failed by an internal error (after the other
/// images), else 0 when everything asked for was done (`complete`), else 1.
int BatchExit(int internal_errors, bool complete);

/// The command line as given, for the fingerprint of a dataset command's outputs.
struct Invocation {
  int argc{0};
  char** argv{nullptr};
};

/// One command: its subcommand of the application, and what runs it once parsed (the exit code).
struct Command {
  CLI::App* app{nullptr};
  std::function<int()> run;
};

Command AddPlan(CLI::App& app);
Command AddTable1(CLI::App& app);
Command AddProduct(CLI::App& app);
Command AddGenerate(CLI::App& app);
Command AddBoard(CLI::App& app);
Command AddCalibrate(CLI::App& app);
Command AddCalibrateIntrinsics(CLI::App& app);
Command AddCalibrationReport(CLI::App& app);
Command AddLocalize(CLI::App& app, const Invocation& invocation);
Command AddEvaluate(CLI::App& app);
Command AddSegment(CLI::App& app, const Invocation& invocation);
Command AddRun(CLI::App& app, const Invocation& invocation);
Command AddDemo(CLI::App& app);
Command AddMerge(CLI::App& app);
Command AddReport(CLI::App& app);

/// A progress bar on stderr: redrawn in place on a terminal, a line per 10 % otherwise.
class ProgressBar {
 public:
  explicit ProgressBar(std::string what);
  void operator()(int done, int total);

 private:
  std::string what_;
  bool tty_;
  std::chrono::steady_clock::time_point start_;
  int last_decile_{-1};
  int first_done_{-1};
};

}  // namespace stablegrasp::cli
