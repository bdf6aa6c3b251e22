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
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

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

BatchSummary ForEachImage(const datasets::BopImageList& full_list, const std::string& out_dir,
                          const std::function<json(const datasets::BopImage&)>& process,
                          const BatchParams& params) {
  const auto start = core::Clock::now();
  const datasets::BopImageList list = TakeShard(full_list, params.shard);
  const fs::path scenes = fs::path(out_dir) / "scenes";
  fs::create_directories(scenes);
  // What a killed run left half-written (outputs are written beside, as *.partial*, and renamed).
  for (const char* sub : {"scenes", "labels", "figures"}) {
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(fs::path(out_dir) / sub, ec))
      if (e.path().filename().string().find(".partial") != std::string::npos)
        fs::remove(e.path(), ec);
  }
  BatchSummary summary;
  // Every item by name: a problem of the list, or an image to process (or keep).
  struct Item {
    std::string name;
    const datasets::BopImage* image{nullptr};
    std::string problem;
  };
  std::vector<Item> items;
  for (const auto& [name, why] : list.problems) items.push_back({name, nullptr, why});
  for (const datasets::BopImage& image : list.images) items.push_back({image.name(), &image, ""});
  std::stable_sort(items.begin(), items.end(),
                   [](const Item& a, const Item& b) { return a.name < b.name; });
  const int total = static_cast<int>(items.size());
  summary.results.assign(items.size(), json());
  std::vector<size_t> todo;
  for (size_t k = 0; k < items.size(); ++k) {
    const Item& item = items[k];
    if (params.resume && item.image != nullptr) {
      const fs::path file = scenes / (item.name + ".json");
      std::error_code ec;
      if (fs::is_regular_file(file, ec)) {
        try {
          json j = datasets::ReadJsonFile(file.string());
          if (j.value("ok", false) && j.value("fingerprint", std::string()) == params.fingerprint &&
              (!params.outputs_complete || params.outputs_complete(item.name))) {
            summary.results[k] = std::move(j);
            ++summary.resumed;
            continue;
          }
        } catch (const std::exception&) {  // unreadable or truncated: processed again
        }
      }
    }
    todo.push_back(k);
  }
  std::mutex progress_mutex;
  int done = summary.resumed;
  if (params.progress) params.progress(done, total);  // the images kept, before any work
  // Tests of the exit codes make one image fail as a bug would (an exception that is not an
  // input error): STABLEGRASP_TEST_INTERNAL_ERROR=scene_im, e.g. 000000_000001.
  const char* fault = std::getenv("STABLEGRASP_TEST_INTERNAL_ERROR");
  auto one = [&](size_t k) {
    const Item& item = items[k];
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
    summary.results[k] = std::move(j);
    const std::lock_guard<std::mutex> lock(progress_mutex);
    ++done;
    if (params.progress) params.progress(done, total);
  };
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int jobs = std::clamp(params.jobs > 0 ? params.jobs : cores, 1,
                              std::max(1, static_cast<int>(todo.size())));
  if (jobs == 1) {
    for (const size_t k : todo) one(k);
  } else {
    std::atomic<size_t> next{0};
    std::vector<std::thread> workers;
    for (int t = 0; t < jobs; ++t)
      workers.emplace_back([&] {
        for (size_t n = next++; n < todo.size(); n = next++) one(todo[n]);
      });
    for (std::thread& w : workers) w.join();
  }
  BatchSummary out = SummarizeResults(std::move(summary.results));
  out.resumed = summary.resumed;
  for (const Item& item : items) out.names.push_back(item.name);
  out.seconds = core::MillisecondsSince(start) / 1e3;
  return out;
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

void WriteLabelPng(const std::string& path, const core::Image<int32_t>& labels) {
  cv::Mat m(labels.height, labels.width, CV_16UC1);
  for (int y = 0; y < labels.height; ++y)
    for (int x = 0; x < labels.width; ++x) {
      const int l = labels.at(x, y);
      core::ThrowInputErrorUnless(l >= 0 && l <= 65535,
                                  "label " + std::to_string(l) + " does not fit a 16-bit PNG");
      m.at<uint16_t>(y, x) = static_cast<uint16_t>(l);
    }
  fs::create_directories(fs::path(path).parent_path());
  const std::string partial = path + ".partial.png";
  if (!cv::imwrite(partial, m) || std::rename(partial.c_str(), path.c_str()) != 0) {
    std::remove(partial.c_str());
    throw core::InputError("cannot write '" + path + "'");
  }
}

core::Image<int32_t> ReadLabelPng(const std::string& path) {
  datasets::CheckImageSize(path);
  const cv::Mat m = cv::imread(path, cv::IMREAD_ANYDEPTH | cv::IMREAD_GRAYSCALE);
  core::ThrowInputErrorUnless(!m.empty() && (m.type() == CV_16UC1 || m.type() == CV_8UC1),
                              "missing or unreadable label image '" + path + "'");
  core::Image<int32_t> out(m.cols, m.rows);
  for (int y = 0; y < m.rows; ++y)
    for (int x = 0; x < m.cols; ++x)
      out.at(x, y) = m.type() == CV_16UC1 ? m.at<uint16_t>(y, x) : m.at<uint8_t>(y, x);
  return out;
}

}  // namespace stablegrasp::pipeline
