// `stablegrasp table1`: the shape of the paper's Table I (initial against final SSM).

#include <iostream>

#include "pipeline/cli/command.h"
#include "pipeline/paper_table.h"

namespace stablegrasp::cli {

Command AddTable1(CLI::App& app) {
  struct Options {
    uint64_t seed = 1;
    double spacing = 1.5;
  };
  auto o = std::make_shared<Options>();
  auto* table = app.add_subcommand(
      "table1", "Reproduce the shape of the paper's Table I (initial vs final SSM)");
  table->add_option("--seed", o->seed, "Random seed")->capture_default_str();
  table->add_option("--spacing", o->spacing, "Node spacing in mm")->capture_default_str();
  return {table, [o] {
            std::cout << pipeline::FormatPaperTable(
                pipeline::MakePaperTable(o->seed, 1e-3 * o->spacing));
            return kExitOk;
          }};
}

}  // namespace stablegrasp::cli
