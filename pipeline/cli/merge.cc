// `stablegrasp merge`: the output folders of one dataset command's shards into one.

#include "pipeline/merge.h"

#include <cstdio>

#include "pipeline/cli/command.h"

namespace stablegrasp::cli {

Command AddMerge(CLI::App& app) {
  struct Options {
    std::vector<std::string> shards;
    std::string out;
  };
  auto o = std::make_shared<Options>();
  auto* merge = app.add_subcommand(
      "merge",
      "The output folders of the shards of one localize, segment or run (--shard i/N, a Slurm "
      "array) into one: scene JSONs, labels, figures, the BOP19 CSV and the summary");
  merge->footer(kExitCodes);
  merge->add_option("shards", o->shards, "The shards' --out folders")->required()->expected(-1);
  merge->add_option("--out", o->out, "Merged output folder")->required();
  return {merge, [o] {
            const auto m = pipeline::MergeShards(o->shards, o->out);
            std::printf("merged %zu %s shard(s): %d images (%d failed); wrote %s\n",
                        o->shards.size(), m.command.c_str(), m.images, m.failed, o->out.c_str());
            for (const auto& s : m.missing_shards) std::printf("  missing shard %s\n", s.c_str());
            if (!m.missing_images.empty())
              std::printf(
                  "  %zu images of the given shards have no result (first: %s): resubmit their "
                  "shards with --resume\n",
                  m.missing_images.size(), m.missing_images.front().c_str());
            return BatchExit(m.internal_errors, m.complete() && m.failed == 0);
          }};
}

}  // namespace stablegrasp::cli
