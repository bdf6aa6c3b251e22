#include "pipeline/calibration_io.h"

#include <zlib.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "core/error.h"
#include "datasets/json_io.h"
#include "datasets/limits.h"

namespace stablegrasp::pipeline {
namespace {

using core::InputError;
using nlohmann::json;

}  // namespace

datasets::TagBoard ReadBoard(const std::string& path) {
  const json root = datasets::ReadJsonFile(path);
  return datasets::BoardFromJson(root.contains("board") ? root.at("board") : root,
                                 "board file '" + path + "'");
}

void WriteBoard(const std::string& path, const datasets::TagBoard& board) {
  json j = datasets::BoardToJson(board);
  j["units"] = "m";
  datasets::WriteJsonFile(path, j);
}

json IntrinsicsToJson(const core::CameraIntrinsics& k) {
  return {{"width", k.width}, {"height", k.height},        {"fx", k.fx}, {"fy", k.fy}, {"cx", k.cx},
          {"cy", k.cy},       {"distortion", k.distortion}};
}

core::CameraIntrinsics ReadIntrinsics(const std::string& path,
                                      std::optional<Eigen::Vector2i> image_size, int im_id) {
  const json root = datasets::ReadJsonFile(path);
  core::CameraIntrinsics k;
  try {
    const json* cam = &root;
    if (root.contains("intrinsics"))
      cam = &root.at("intrinsics");
    else if (root.contains(std::to_string(im_id)) && root[std::to_string(im_id)].contains("cam_K"))
      cam = &root[std::to_string(im_id)];
    if (cam->contains("cam_K")) {
      const auto& K = cam->at("cam_K");
      k.fx = K.at(0), k.cx = K.at(2), k.fy = K.at(4), k.cy = K.at(5);
      if (cam->contains("cam_dist"))
        k.distortion = cam->at("cam_dist").get<std::array<double, 5>>();
    } else {
      k.fx = cam->at("fx"), k.fy = cam->at("fy"), k.cx = cam->at("cx"), k.cy = cam->at("cy");
      if (cam->contains("distortion"))
        k.distortion = cam->at("distortion").get<std::array<double, 5>>();
    }
    if (cam->contains("width")) {
      k.width = cam->at("width"), k.height = cam->at("height");
    } else if (image_size) {
      k.width = image_size->x(), k.height = image_size->y();
    } else {
      throw InputError("intrinsics file '" + path + "' gives no image size");
    }
  } catch (const json::exception& e) {
    throw InputError("intrinsics file '" + path +
                     "' is malformed (needs fx, fy, cx, cy or cam_K): " + e.what());
  }
  k.Validate();
  if (image_size && (k.width != image_size->x() || k.height != image_size->y())) {
    std::ostringstream msg;
    msg << "intrinsics in '" << path << "' are for " << k.width << "x" << k.height
        << " but the image is " << image_size->x() << "x" << image_size->y();
    throw InputError(msg.str());
  }
  return k;
}

json CalibrationToJson(const perception::CellCalibration& c,
                       const std::optional<core::Pose>& X_RC) {
  json per_tag = json::array();
  for (const auto& t : c.per_tag) per_tag.push_back({{"id", t.id}, {"rms_px", t.rms_px}});
  json cov = json::array();
  for (int r = 0; r < 6; ++r) {
    json row = json::array();
    for (int k = 0; k < 6; ++k) row.push_back(c.covariance(r, k));
    cov.push_back(row);
  }
  json j = {
      {"units", "m"},
      {"solved", c.solved},
      {"reliable", c.reliable},
      {"reason", c.reason},
      {"X_CK", datasets::PoseToJson(c.X_CK)},
      {"intrinsics", IntrinsicsToJson(c.camera)},
      {"tags_used", c.tags_used},
      {"tags_ignored", c.tags_ignored},
      {"per_tag", per_tag},
      {"rms_px", c.rms_px},
      {"uncertainty",
       {{"position_sigma_m", {c.position_sigma.x(), c.position_sigma.y(), c.position_sigma.z()}},
        {"rotation_sigma_deg",
         {c.rotation_sigma.x() * 180 / M_PI, c.rotation_sigma.y() * 180 / M_PI,
          c.rotation_sigma.z() * 180 / M_PI}},
        {"covariance_rvec_tvec_KC", cov}}},
      {"ambiguity_ratio", std::isfinite(c.ambiguity) ? json(c.ambiguity) : json(nullptr)}};
  if (c.alternative_X_CK) j["alternative_X_CK"] = datasets::PoseToJson(*c.alternative_X_CK);
  if (X_RC) {
    j["X_RC"] = datasets::PoseToJson(*X_RC);
    j["X_RK"] = datasets::PoseToJson(*X_RC * c.X_CK);
  }
  return j;
}

std::optional<core::Pose> ReadRobotBase(const std::string& path) {
  if (path.empty()) return std::nullopt;
  const nlohmann::json j = datasets::ReadJsonFile(path);  // names the file when missing or corrupt
  if (!j.contains("X_RC")) return std::nullopt;
  try {
    return datasets::PoseFromJson(j.at("X_RC"));
  } catch (const nlohmann::json::exception& e) {
    throw core::InputError("cell config '" + path + "' has a malformed X_RC: " + e.what());
  }
}

perception::CellCalibration ReadCalibration(const std::string& path) {
  const json j = datasets::ReadJsonFile(path);
  perception::CellCalibration c;
  try {
    c.X_CK = datasets::PoseFromJson(j.at("X_CK"));
    c.solved = j.value("solved", true);
    c.reliable = j.value("reliable", true);
    c.reason = j.value("reason", "");
    c.rms_px = j.value("rms_px", 0.0);
  } catch (const json::exception& e) {
    throw InputError("calibration file '" + path + "' is malformed: " + e.what());
  }
  c.camera = ReadIntrinsics(path);
  return c;
}

core::GrayImage ReadGrayImage(const std::string& path) {
  if (!std::filesystem::exists(path)) throw InputError("image '" + path + "' does not exist");
  datasets::CheckImageSize(path);
  cv::Mat m;
  try {
    m = cv::imread(path, cv::IMREAD_GRAYSCALE);
  } catch (const cv::Exception&) {
  }
  if (m.empty()) throw InputError("image '" + path + "' is unreadable or corrupt");
  core::GrayImage g(m.cols, m.rows);
  for (int y = 0; y < m.rows; ++y)
    std::copy(m.ptr<uint8_t>(y), m.ptr<uint8_t>(y) + m.cols, &g.at(0, y));
  return g;
}

core::GrayImage RenderBoardImage(const datasets::TagBoard& board, double dpi, double margin) {
  datasets::ValidateBoard(board);
  core::ThrowInputErrorUnless(dpi >= 50 && dpi <= 2400, "dpi must be in 50..2400");
  const datasets::BoardTexture texture(board);
  int border = 0;
  const core::GrayImage bitmap = datasets::TagBitmap(board.family, board.tags.front().id, &border);
  const double half = 0.5 * board.tag_size * bitmap.width / border;  // with the white border
  Eigen::Vector2d lo(1e9, 1e9), hi(-1e9, -1e9);
  for (const auto& t : board.tags) {
    lo = lo.cwiseMin(t.X_CT.translation().head<2>() - Eigen::Vector2d(half, half));
    hi = hi.cwiseMax(t.X_CT.translation().head<2>() + Eigen::Vector2d(half, half));
  }
  lo.array() -= margin, hi.array() += margin;
  const double px_per_m = dpi / 0.0254;
  const int w = static_cast<int>(std::ceil((hi.x() - lo.x()) * px_per_m));
  const int h = static_cast<int>(std::ceil((hi.y() - lo.y()) * px_per_m));
  core::ThrowInputErrorUnless(static_cast<double>(w) * h < 4e8,
                              "the board print would be too large: lower the dpi");
  core::GrayImage img(w, h, 255);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const Eigen::Vector3d p(lo.x() + (x + 0.5) / px_per_m, hi.y() - (y + 0.5) / px_per_m, 0);
      const float v = texture.Sample(p);
      if (v >= 0) img.at(x, y) = static_cast<uint8_t>(std::lround(255 * v));
    }
  return img;
}

void WritePng(const std::string& path, const core::GrayImage& image) {
  const cv::Mat m(image.height, image.width, CV_8UC1, const_cast<uint8_t*>(image.data.data()));
  // Written beside (keeping the extension OpenCV picks the format by) and renamed.
  const std::filesystem::path p(path);
  const std::string partial =
      (p.parent_path() / (p.stem().string() + ".partial" + p.extension().string())).string();
  bool ok = false;
  try {
    ok = cv::imwrite(partial, m) && std::rename(partial.c_str(), path.c_str()) == 0;
  } catch (const cv::Exception&) {
  }
  if (!ok) {
    std::remove(partial.c_str());
    throw InputError("cannot write image '" + path + "'");
  }
}

void WritePdf(const std::string& path, const core::GrayImage& image, double dpi) {
  // A minimal PDF 1.4: one page, one Flate-compressed 8-bit DeviceGray image XObject.
  const double wpt = image.width * 72.0 / dpi, hpt = image.height * 72.0 / dpi;
  std::ostringstream content;
  content << "q " << wpt << " 0 0 " << hpt << " 0 0 cm /Im0 Do Q\n";
  const std::string stream = content.str();
  std::vector<std::string> objects;
  objects.push_back("<< /Type /Catalog /Pages 2 0 R >>");
  objects.push_back("<< /Type /Pages /Kids [3 0 R] /Count 1 >>");
  std::ostringstream page;
  page << "<< /Type /Page /Parent 2 0 R /MediaBox [0 0 " << wpt << " " << hpt
       << "] /Resources << /XObject << /Im0 5 0 R >> >> /Contents 4 0 R >>";
  objects.push_back(page.str());
  objects.push_back("<< /Length " + std::to_string(stream.size()) + " >>\nstream\n" + stream +
                    "endstream");
  uLongf packed_size = compressBound(static_cast<uLong>(image.data.size()));
  std::string pixels(packed_size, '\0');
  if (compress2(reinterpret_cast<Bytef*>(pixels.data()), &packed_size, image.data.data(),
                static_cast<uLong>(image.data.size()), Z_BEST_COMPRESSION) != Z_OK)
    throw InputError("cannot compress the board image for '" + path + "'");
  pixels.resize(packed_size);
  std::ostringstream img;
  img << "<< /Type /XObject /Subtype /Image /Width " << image.width << " /Height " << image.height
      << " /ColorSpace /DeviceGray /BitsPerComponent 8 /Filter /FlateDecode /Length "
      << pixels.size() << " >>\nstream\n"
      << pixels << "\nendstream";
  objects.push_back(img.str());
  std::vector<size_t> offsets;
  std::string out = "%PDF-1.4\n";
  for (size_t i = 0; i < objects.size(); ++i) {
    offsets.push_back(out.size());
    out += std::to_string(i + 1) + " 0 obj\n" + objects[i] + "\nendobj\n";
  }
  const size_t xref = out.size();
  char line[32];
  out += "xref\n0 " + std::to_string(objects.size() + 1) + "\n0000000000 65535 f \n";
  for (size_t o : offsets) {
    std::snprintf(line, sizeof(line), "%010zu 00000 n \n", o);
    out += line;
  }
  out += "trailer\n<< /Size " + std::to_string(objects.size() + 1) +
         " /Root 1 0 R >>\nstartxref\n" + std::to_string(xref) + "\n%%EOF\n";
  datasets::WriteTextFile(path, out);  // written beside and renamed
}

}  // namespace stablegrasp::pipeline
