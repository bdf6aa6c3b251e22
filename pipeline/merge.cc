#include "pipeline/merge.h"

#include <algorithm>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "core/error.h"
#include "datasets/json_io.h"
#include "pipeline/batch.h"
#include "pipeline/localize.h"
#include "pipeline/run.h"
#include "pipeline/segment.h"

namespace stablegrasp::pipeline {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

/// Copies `from` to `to`, written beside and renamed.
void CopyFile(const fs::path& from, const fs::path& to) {
  fs::create_directories(to.parent_path());
  const fs::path partial =
      to.parent_path() / (to.stem().string() + ".partial" + to.extension().string());
  std::error_code ec;
  fs::copy_file(from, partial, fs::copy_options::overwrite_existing, ec);
  if (!ec) fs::rename(partial, to, ec);
  if (ec) {
    fs::remove(partial);
    throw core::InputError("cannot copy '" + from.string() + "' to '" + to.string() +
                           "': " + ec.message());
  }
}

/// 'text', quoted (built by appending: GCC 12 warns falsely of "'" + std::string, PR 105651).
std::string Quoted(const std::string& text) {
  std::string q(1, '\'');
  q += text;
  q += '\'';
  return q;
}

bool IsPartial(const fs::path& p) {
  return p.filename().string().find(".partial") != std::string::npos;
}

/// The shards' summaries, each checked to be a batch summary.
std::vector<json> ReadSummaries(const std::vector<std::string>& shard_dirs,
                                const std::string& out_dir) {
  std::error_code ec;
  std::vector<json> summaries;
  for (const std::string& dir : shard_dirs) {
    if (fs::exists(out_dir) && fs::equivalent(dir, out_dir, ec))
      throw core::InputError("--out '" + out_dir + "' is one of the shards");
    const fs::path file = fs::path(dir) / "summary.json";
    core::ThrowInputErrorUnless(fs::is_regular_file(file),
                                "'" + dir +
                                    "' has no summary.json: not a batch output, or its "
                                    "shard has not finished (resubmit it with --resume)");
    json s = datasets::ReadJsonFile(file.string());
    core::ThrowInputErrorUnless(s.contains("command") && s.contains("fingerprint") &&
                                    s.contains("shard") && s.contains("shard_images"),
                                Quoted(file.string()) +
                                    " is not a summary of localize, segment or run "
                                    "(no command, fingerprint, shard or shard_images)");
    summaries.push_back(std::move(s));
  }
  return summaries;
}

/// The shards are of one command, fingerprint and count, none twice; the missing ones listed.
void CheckShards(const std::vector<std::string>& shard_dirs, const std::vector<json>& summaries,
                 const std::string& fingerprint, MergeResult& out) {
  std::map<int, std::string> by_index;
  int count = -1;
  for (size_t i = 0; i < summaries.size(); ++i) {
    const json& s = summaries[i];
    if (s.at("fingerprint") != fingerprint)
      throw core::InputError(
          "'" + shard_dirs[i] + "' and '" + shard_dirs[0] +
          "' come from different commands, parameters, versions or datasets:\n  " +
          s.at("fingerprint").get<std::string>() + "\n  " + fingerprint);
    const Shard shard = ParseShard(s.at("shard").get<std::string>());
    if (count < 0) count = shard.count;
    core::ThrowInputErrorUnless(shard.count == count,
                                "'" + shard_dirs[i] + "' is shard " + shard.ToString() +
                                    ", the others are of " + std::to_string(count));
    if (by_index.count(shard.index) != 0)
      throw core::InputError("'" + shard_dirs[i] + "' and '" + by_index[shard.index] +
                             "' are both shard " + shard.ToString() + ": they overlap");
    by_index[shard.index] = shard_dirs[i];
  }
  for (int k = 0; k < count; ++k)
    if (by_index.count(k) == 0) out.missing_shards.push_back(Shard{k, count}.ToString());

}

/// Every shard's scene JSONs, each image from one shard only, sorted by image.
struct ShardResults {
  std::map<std::string, std::string> owner;  ///< image name -> shard folder
  std::vector<json> results;
  std::vector<std::string> expected;  ///< The images the shards were given.
};
ShardResults CollectResults(const std::vector<std::string>& shard_dirs,
                            const std::vector<json>& summaries, const std::string& fingerprint,
                            MergeResult& out) {
  std::error_code ec;
  ShardResults r;
  for (size_t i = 0; i < shard_dirs.size(); ++i) {
    const fs::path dir(shard_dirs[i]);
    for (const json& n : summaries[i]["shard_images"]) r.expected.push_back(n.get<std::string>());
    for (const auto& e : fs::directory_iterator(dir / "scenes", ec)) {
      if (e.path().extension() != ".json" || IsPartial(e.path())) continue;
      const std::string name = e.path().stem().string();
      if (r.owner.count(name) != 0)
        throw core::InputError("image " + name + " is in two shards, '" + r.owner[name] + "' and '" +
                               shard_dirs[i] + "': they overlap");
      r.owner[name] = shard_dirs[i];
      json j = datasets::ReadJsonFile(e.path().string());
      core::ThrowInputErrorUnless(j.value("fingerprint", std::string()) == fingerprint,
                                  Quoted(e.path().string()) +
                                      " was made by another run than its "
                                      "shard's summary (fingerprint differs)");
      r.results.push_back(std::move(j));
    }
  }
  std::sort(r.expected.begin(), r.expected.end());
  for (const std::string& name : r.expected)
    if (r.owner.count(name) == 0) out.missing_images.push_back(name);
  std::sort(r.results.begin(), r.results.end(), [](const json& a, const json& b) {
    return a.value("image", std::string()) < b.value("image", std::string());
  });
  return r;
}

/// The scene JSONs, label images and figures into out_dir.
void CopyOutputs(const std::vector<std::string>& shard_dirs, const ShardResults& r,
                 const std::string& out_dir) {
  std::error_code ec;
  fs::create_directories(fs::path(out_dir) / "scenes");
  for (const auto& [name, dir] : r.owner) {
    CopyFile(fs::path(dir) / "scenes" / (name + ".json"),
             fs::path(out_dir) / "scenes" / (name + ".json"));
  }
  for (const std::string& dir : shard_dirs)
    for (const char* sub : {"labels", "figures"})
      for (const auto& e : fs::directory_iterator(fs::path(dir) / sub, ec))
        if (e.is_regular_file() && !IsPartial(e.path()))
          CopyFile(e.path(), fs::path(out_dir) / sub / e.path().filename());

}

/// The merged summary.json's counts (and BOP CSV) as the command writes them.
json SummaryOf(const std::string& command, BatchSummary& batch, const json& first,
               std::string& csv) {
  json summary;
  if (command == "localize") {
    SummarizeLocalize(batch, csv, summary);
    summary["cell_frame"] = first.value("cell_frame", json());
    summary["sensor"] = first.value("sensor", json());
  } else if (command == "run") {
    SummarizeRun(batch, csv, summary);
  } else if (command == "segment") {
    summary = SegmentSummaryJson(batch);
    summary["labels"] = first.value("labels", json());
  } else {
    throw core::InputError("merge: unknown command '" + command + "' in the summaries");
  }
  return summary;
}

MergeResult MergeShardsOf(const std::vector<std::string>& shard_dirs, const std::string& out_dir) {
  core::ThrowInputErrorUnless(!shard_dirs.empty(), "merge needs the shards' output folders");
  core::ThrowInputErrorUnless(!out_dir.empty(), "--out is required");
  const std::vector<json> summaries = ReadSummaries(shard_dirs, out_dir);
  MergeResult out;
  out.command = summaries[0].at("command").get<std::string>();
  const std::string fingerprint = summaries[0].at("fingerprint").get<std::string>();
  CheckShards(shard_dirs, summaries, fingerprint, out);
  ShardResults r = CollectResults(shard_dirs, summaries, fingerprint, out);
  CopyOutputs(shard_dirs, r, out_dir);
  BatchSummary batch = SummarizeResults(std::move(r.results));
  std::string csv;
  json summary = SummaryOf(out.command, batch, summaries[0], csv);
  double seconds = 0;
  for (const json& s : summaries) seconds += s.value("seconds", 0.0);
  summary["command"] = out.command;
  summary["fingerprint"] = fingerprint;
  summary["shard"] = "merged";
  summary["merged_from"] = shard_dirs;
  summary["shard_images"] = r.expected;
  summary["missing_shards"] = out.missing_shards;
  summary["missing_images"] = out.missing_images;
  summary["seconds"] = seconds;  // of the shards' processes, added up
  if (!csv.empty()) datasets::WriteTextFile((fs::path(out_dir) / "poses_bop19.csv").string(), csv);
  datasets::WriteJsonFile((fs::path(out_dir) / "summary.json").string(), summary);
  out.images = batch.images;
  out.failed = batch.failed;
  out.internal_errors = batch.internal_errors;
  return out;
}

}  // namespace

MergeResult MergeShards(const std::vector<std::string>& shard_dirs, const std::string& out_dir) {
  // Summaries and scene JSONs of another shape than ours are input errors, not internal ones.
  try {
    return MergeShardsOf(shard_dirs, out_dir);
  } catch (const nlohmann::json::exception& e) {
    throw core::InputError(std::string("malformed shard output: ") + e.what());
  }
}

}  // namespace stablegrasp::pipeline
