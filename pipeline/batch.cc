#include "pipeline/batch.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <mutex>
#include <thread>

#include "core/error.h"
#include "core/process.h"
#include "datasets/json_io.h"
#include "datasets/limits.h"

namespace stablegrasp::pipeline {

namespace fs = std::filesystem;
using nlohmann::json;

void SetImageError(json& j, const std::exception& e) {
  if (dynamic_cast<const core::InputError*>(&e) != nullptr) {
    j["error"] = e.what();
  } else {  // a bug or the system (memory, disk)
    j["error"] = std::string("internal error: ") + e.what();
    j["internal_error"] = true;
  }
}

std::string Shard::ToString() const { return std::to_string(index) + "/" + std::to_string(count); }

Shard ParseShard(const std::string& text) {
  const size_t slash = text.find('/');
  Shard s;
  size_t used_i = 0, used_n = 0;
  try {
    if (slash == std::string::npos) throw std::invalid_argument("no slash");
    const std::string i = text.substr(0, slash), n = text.substr(slash + 1);
    s.index = std::stoi(i, &used_i);
    s.count = std::stoi(n, &used_n);
    if (used_i != i.size() || used_n != n.size()) throw std::invalid_argument("trailing");
  } catch (const std::exception&) {
    throw core::InputError("--shard must be i/N (e.g. 0/4), not '" + text + "'");
  }
  core::ThrowInputErrorUnless(s.count >= 1 && s.index >= 0 && s.index < s.count,
                              "--shard " + text + ": needs N >= 1 and 0 <= i < N");
  return s;
}

std::optional<Shard> ShardFromEnvironment() {
  const char* id = std::getenv("SLURM_ARRAY_TASK_ID");
  const char* count = std::getenv("SLURM_ARRAY_TASK_COUNT");
  if (id == nullptr || count == nullptr) return std::nullopt;
  const char* min = std::getenv("SLURM_ARRAY_TASK_MIN");
  try {
    const int first = min != nullptr ? std::stoi(min) : 0;
    return ParseShard(std::to_string(std::stoi(id) - first) + "/" + count);
  } catch (const std::logic_error&) {
    throw core::InputError(std::string("SLURM_ARRAY_TASK_ID=") + id + " / SLURM_ARRAY_TASK_COUNT=" +
                           count + " do not make a shard");
  }
}

datasets::BopImageList TakeShard(const datasets::BopImageList& list, const Shard& shard) {
  if (shard.count == 1) return list;
  // One order over images and problems: by name.
  std::vector<std::pair<std::string, int>> names;  // name, index (>= 0 image, < 0 problem)
  for (size_t i = 0; i < list.images.size(); ++i)
    names.emplace_back(list.images[i].name(), static_cast<int>(i));
  for (size_t i = 0; i < list.problems.size(); ++i)
    names.emplace_back(list.problems[i].first, -1 - static_cast<int>(i));
  std::stable_sort(names.begin(), names.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  datasets::BopImageList out;
  for (size_t k = 0; k < names.size(); ++k) {
    if (static_cast<int>(k % static_cast<size_t>(shard.count)) != shard.index) continue;
    const int i = names[k].second;
    if (i >= 0)
      out.images.push_back(list.images[static_cast<size_t>(i)]);
    else
      out.problems.push_back(list.problems[static_cast<size_t>(-1 - i)]);
  }
  return out;
}

std::string DatasetId(const std::string& dir, const std::string& split, bool one_scene) {
  uint64_t h = 1469598103934665603ull;  // FNV-1a
  auto add = [&h](const std::string& bytes) {
    for (const unsigned char c : bytes) h = (h ^ c) * 1099511628211ull;
    h = (h ^ 0xff) * 1099511628211ull;  // a separator
  };
  std::vector<fs::path> scenes;
  std::error_code ec;
  if (one_scene) {
    scenes.push_back(fs::path(dir));
  } else {
    for (const auto& e : fs::directory_iterator(fs::path(dir) / split, ec))
      if (e.is_directory()) scenes.push_back(e.path());
  }
  std::sort(scenes.begin(), scenes.end());
  for (const fs::path& scene : scenes) {
    add(scene.filename().string());
    std::ifstream f(scene / "scene_camera.json", std::ios::binary);
    add(std::string(std::istreambuf_iterator<char>(f), {}));
  }
  char hex[17];
  std::snprintf(hex, sizeof(hex), "%016llx", static_cast<unsigned long long>(h));
  return (one_scene ? "scene-" : "") + std::string(hex);
}

namespace {

/// Removes what a killed run left half-written (outputs are written beside, as *.partial*, and
/// renamed).
void RemovePartials(const std::string& out_dir) {
  for (const char* sub : {"scenes", "labels", "figures"}) {
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(fs::path(out_dir) / sub, ec))
      if (e.path().filename().string().find(".partial") != std::string::npos)
        fs::remove(e.path(), ec);
  }
}

/// Every item by name: a problem of the list, or an image to process (or keep).
struct Item {
  std::string name;
  const datasets::BopImage* image{nullptr};
  std::string problem;
};
std::vector<Item> ItemsOf(const datasets::BopImageList& list) {
  std::vector<Item> items;
  for (const auto& [name, why] : list.problems) items.push_back({name, nullptr, why});
  for (const datasets::BopImage& image : list.images) items.push_back({image.name(), &image, ""});
  std::stable_sort(items.begin(), items.end(),
                   [](const Item& a, const Item& b) { return a.name < b.name; });
  return items;
}

/// The JSON an earlier run left for the item, when --resume keeps it.
std::optional<json> Kept(const Item& item, const fs::path& scenes, const BatchParams& params) {
  if (!params.resume || item.image == nullptr) return std::nullopt;
  const fs::path file = scenes / (item.name + ".json");
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) return std::nullopt;
  try {
    json j = datasets::ReadJsonFile(file.string());
    if (j.value("ok", false) && j.value("fingerprint", std::string()) == params.fingerprint &&
        (!params.outputs_complete || params.outputs_complete(item.name)))
      return j;
  } catch (const std::exception&) {  // unreadable or truncated: processed again
  }
  return std::nullopt;
}

/// One item's JSON, written to scenes/; an error fails this item only.
json ProcessItem(const Item& item, const fs::path& scenes,
                 const std::function<json(const datasets::BopImage&)>& process,
                 const BatchParams& params) {
  // Tests of the exit codes make one image fail as a bug would (an exception that is not an
  // input error): STABLEGRASP_TEST_INTERNAL_ERROR=scene_im, e.g. 000000_000001.
  const char* fault = std::getenv("STABLEGRASP_TEST_INTERNAL_ERROR");
  json j;
  if (item.image == nullptr) {
    j = {{"ok", false}, {"error", item.problem}};
  } else {
    try {
      if (fault != nullptr && item.name == fault)
        throw std::logic_error("injected by STABLEGRASP_TEST_INTERNAL_ERROR");
      j = process(*item.image);
      if (!j.contains("ok")) j["ok"] = true;
    } catch (const std::exception& e) {  // input errors, bugs, the system: the batch goes on
      j = {{"ok", false}};
      SetImageError(j, e);
    }
    j["scene_dir"] = item.image->scene_dir;
    j["scene_id"] = item.image->scene_id;
    j["im_id"] = item.image->im_id;
  }
  j["image"] = item.name;
  j["fingerprint"] = params.fingerprint;
  try {
    datasets::WriteJsonFile((scenes / (item.name + ".json")).string(), j);
  } catch (const std::exception& e) {  // the disk: this image failed, the batch goes on
    j["ok"] = false;
    j["error"] = std::string("internal error: ") + e.what();
    j["internal_error"] = true;
  }
  return j;
}

/// Runs `one` on every index of `todo`, on `jobs` threads.
void RunJobs(const std::vector<size_t>& todo, int jobs, const std::function<void(size_t)>& one) {
  if (jobs == 1) {
    for (const size_t k : todo) one(k);
    return;
  }
  std::atomic<size_t> next{0};
  std::vector<std::thread> workers;
  for (int t = 0; t < jobs; ++t)
    workers.emplace_back([&] {
      for (size_t n = next++; n < todo.size(); n = next++) one(todo[n]);
    });
  for (std::thread& w : workers) w.join();
}

}  // namespace

BatchSummary ForEachImage(const datasets::BopImageList& full_list, const std::string& out_dir,
                          const std::function<json(const datasets::BopImage&)>& process,
                          const BatchParams& params) {
  const auto start = core::Clock::now();
  const datasets::BopImageList list = TakeShard(full_list, params.shard);
  const fs::path scenes = fs::path(out_dir) / "scenes";
  fs::create_directories(scenes);
  RemovePartials(out_dir);
  const std::vector<Item> items = ItemsOf(list);
  const int total = static_cast<int>(items.size());
  std::vector<json> results(items.size());
  int resumed = 0;
  std::vector<size_t> todo;
  for (size_t k = 0; k < items.size(); ++k)
    if (std::optional<json> kept = Kept(items[k], scenes, params))
      results[k] = std::move(*kept), ++resumed;
    else
      todo.push_back(k);
  std::mutex progress_mutex;
  int done = resumed;
  if (params.progress) params.progress(done, total);  // the images kept, before any work
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int jobs = std::clamp(params.jobs > 0 ? params.jobs : cores, 1,
                              std::max(1, static_cast<int>(todo.size())));
  RunJobs(todo, jobs, [&](size_t k) {
    results[k] = ProcessItem(items[k], scenes, process, params);
    const std::lock_guard<std::mutex> lock(progress_mutex);
    ++done;
    if (params.progress) params.progress(done, total);
  });
  BatchSummary out = SummarizeResults(std::move(results));
  out.resumed = resumed;
  for (const Item& item : items) out.names.push_back(item.name);
  out.seconds = core::MillisecondsSince(start) / 1e3;
  return out;
}

void AddWallClockCap(json& summary, const BatchSummary& batch) {
  int capped = 0;
  for (const json& image : batch.results) capped += image.value("wall_clock_cap", false) ? 1 : 0;
  if (capped > 0) summary["wall_clock_cap_images"] = capped;
}

void AddBatchKeys(json& summary, const std::string& command, const BatchParams& params,
                  const BatchSummary& batch) {
  summary["command"] = command;
  summary["shard"] = params.shard.ToString();
  summary["fingerprint"] = params.fingerprint;
  summary["shard_images"] = batch.names;
}

BatchSummary SummarizeResults(std::vector<json> results) {
  BatchSummary summary;
  summary.results = std::move(results);
  for (const json& j : summary.results) {
    summary.images++;
    if (!j.value("ok", false)) {
      summary.failed++;
      summary.failures.push_back(
          {{"image", j.value("image", std::string("?"))}, {"error", j.value("error", "failed")}});
      summary.internal_errors += j.value("internal_error", false) ? 1 : 0;
    }
  }
  return summary;
}

}  // namespace stablegrasp::pipeline
