#include "pipeline/batch.h"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "core/process.h"
#include "datasets/json_io.h"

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

BatchSummary ForEachImage(const datasets::BopImageList& list, const std::string& out_dir,
                          const std::function<json(const datasets::BopImage&)>& process,
                          const std::function<void(int, int)>& progress) {
  const auto start = core::Clock::now();
  const fs::path scenes = fs::path(out_dir) / "scenes";
  fs::create_directories(scenes);
  BatchSummary summary;
  const int total = static_cast<int>(list.images.size() + list.problems.size());
  auto record = [&](const std::string& name, const json& j) {
    summary.images++;
    if (!j.value("ok", false)) {
      summary.failed++;
      summary.failures.push_back({{"image", name}, {"error", j.value("error", "failed")}});
      summary.internal_errors += j.value("internal_error", false) ? 1 : 0;
    }
    datasets::WriteJsonFile((scenes / (name + ".json")).string(), j);
    if (progress) progress(summary.images, total);
  };
  for (const auto& [name, why] : list.problems) record(name, {{"ok", false}, {"error", why}});
  // Tests of the exit codes make one image fail as a bug would (an exception that is not an
  // input error): STABLEGRASP_TEST_INTERNAL_ERROR=scene_im, e.g. 000000_000001.
  const char* fault = std::getenv("STABLEGRASP_TEST_INTERNAL_ERROR");
  for (const datasets::BopImage& image : list.images) {
    json j;
    try {
      if (fault != nullptr && image.name() == fault)
        throw std::logic_error("injected by STABLEGRASP_TEST_INTERNAL_ERROR");
      j = process(image);
      if (!j.contains("ok")) j["ok"] = true;
    } catch (const std::exception& e) {  // input errors, bugs, the system: the batch goes on
      j = {{"ok", false}};
      SetImageError(j, e);
    }
    j["scene_dir"] = image.scene_dir;
    j["scene_id"] = image.scene_id;
    j["im_id"] = image.im_id;
    record(image.name(), j);
  }
  summary.seconds = core::MillisecondsSince(start) / 1e3;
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
