#include "pipeline/cli/command.h"

#include <unistd.h>

#include <cstdio>

namespace stablegrasp::cli {

const char* const kExitCodes =
    "Exit codes: 0 success; 1 finished without a usable result (no force-closure grasp, no "
    "reliable\n"
    "calibration; the result file is still written, with the reason); 2 usage error; 3 unusable "
    "input\n"
    "(missing/corrupt file, invalid parameter); 4 internal error (a dataset command finishes the\n"
    "other images first).";

int BatchExit(int internal_errors, bool complete) {
  return internal_errors > 0 ? kExitInternal : complete ? kExitOk : kExitNoGrasp;
}

ProgressBar::ProgressBar(std::string what)
    : what_(std::move(what)),
      tty_(isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()) {}

void ProgressBar::operator()(int done, int total) {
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

}  // namespace stablegrasp::cli
