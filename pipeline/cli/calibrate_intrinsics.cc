// `stablegrasp calibrate-intrinsics`: camera intrinsics from several board images.

#include <cstdio>

#include "core/error.h"
#include "datasets/json_io.h"
#include "perception/intrinsics_calibration.h"
#include "perception/tag_detection.h"
#include "pipeline/calibration_io.h"
#include "pipeline/cli/command.h"

namespace stablegrasp::cli {
namespace {

struct IntrinsicsOptions {
  std::vector<std::string> images;
  std::string board, out;
  bool no_distortion = false;
};

int RunIntrinsics(const IntrinsicsOptions& o) {
  const auto board = pipeline::ReadBoard(o.board);
  perception::TagDetectorParams p;
  p.family = board.family;
  const perception::TagDetector detector(p);
  std::vector<perception::TagDetections> views;
  int width = 0, height = 0;
  for (const auto& path : o.images) {
    const auto gray = pipeline::ReadGrayImage(path);
    if (width == 0) width = gray.width, height = gray.height;
    if (gray.width != width || gray.height != height)
      throw core::InputError("image '" + path + "' has another size than the first image");
    views.push_back(detector.Detect(gray));
  }
  const auto r = perception::CalibrateIntrinsics(views, board, width, height, !o.no_distortion);
  if (!r.solved) {
    std::printf("intrinsics calibration failed: %s\n", r.reason.c_str());
    return kExitNoGrasp;
  }
  nlohmann::json j = pipeline::IntrinsicsToJson(r.camera);
  j["rms_px"] = r.rms_px;
  j["views_used"] = r.views_used;
  datasets::WriteJsonFile(o.out, j);
  std::printf("fx %.2f fy %.2f cx %.2f cy %.2f, RMS %.3f px from %d views; wrote %s\n", r.camera.fx,
              r.camera.fy, r.camera.cx, r.camera.cy, r.rms_px, r.views_used, o.out.c_str());
  return kExitOk;
}

}  // namespace

Command AddCalibrateIntrinsics(CLI::App& app) {
  auto o = std::make_shared<IntrinsicsOptions>();
  auto* cmd =
      app.add_subcommand("calibrate-intrinsics", "Camera intrinsics from several board images");
  cmd->footer(kExitCodes);
  cmd->add_option("--images", o->images, "Grey images of the board (3 or more)")->required();
  cmd->add_option("--board", o->board, "board.json or scene_cell.json")->required();
  cmd->add_option("--out", o->out, "camera.json to write")->required();
  cmd->add_flag("--no-distortion", o->no_distortion, "Fit a pinhole model without distortion");
  return {cmd, [o] { return RunIntrinsics(*o); }};
}

}  // namespace stablegrasp::cli
