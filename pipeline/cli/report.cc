// `stablegrasp report`: one self-contained HTML page of a localize or run output.

#include "pipeline/report.h"

#include <cstdio>

#include "pipeline/cli/command.h"

namespace stablegrasp::cli {

Command AddReport(CLI::App& app) {
  auto o = std::make_shared<pipeline::ReportParams>();
  auto* report = app.add_subcommand(
      "report",
      "One self-contained HTML page of a localize or run output: tables, latency and quality "
      "histograms, pose-error CDFs, worst cases first with their figures, a baseline's "
      "differences");
  report->footer(kExitCodes);
  report->add_option("--results", o->results_dir, "Output folder of localize or run")->required();
  report->add_option("--baseline", o->baseline_dir, "An earlier output folder to compare with");
  report->add_option("--out", o->out, "The HTML file")->required();
  report->add_option("--max-figures", o->max_figures, "Figures embedded at most")
      ->check(CLI::Range(0, 10000))
      ->capture_default_str();
  return {report, [o] {
            const auto r = pipeline::WriteReport(*o);
            std::printf("wrote %s: %d images, %d objects, %d figures, %.1f kB\n", o->out.c_str(),
                        r.images, r.objects, r.figures, r.bytes / 1024.0);
            return kExitOk;
          }};
}

}  // namespace stablegrasp::cli
