#include "datasets/label_png.h"

#include <cstdio>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "datasets/limits.h"

namespace stablegrasp::datasets {

namespace fs = std::filesystem;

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
  CheckImageSize(path);
  const cv::Mat m = cv::imread(path, cv::IMREAD_ANYDEPTH | cv::IMREAD_GRAYSCALE);
  core::ThrowInputErrorUnless(!m.empty() && (m.type() == CV_16UC1 || m.type() == CV_8UC1),
                              "missing or unreadable label image '" + path + "'");
  core::Image<int32_t> out(m.cols, m.rows);
  for (int y = 0; y < m.rows; ++y)
    for (int x = 0; x < m.cols; ++x)
      out.at(x, y) = m.type() == CV_16UC1 ? m.at<uint16_t>(y, x) : m.at<uint8_t>(y, x);
  return out;
}

}  // namespace stablegrasp::datasets
