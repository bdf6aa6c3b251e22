// `stablegrasp calibrate`: the camera's pose in the cell (X_CK) from one tag image.

#include <cstdio>
#include <optional>

#include "datasets/json_io.h"
#include "perception/cell_calibration.h"
#include "perception/tag_detection.h"
#include "pipeline/calibration_io.h"
#include "pipeline/cli/command.h"

namespace stablegrasp::cli {
namespace {

struct CalibrateOptions {
  std::string image, board, intrinsics, out, cell;
  perception::TagDetectorParams detector;
  bool reject_weak = false;
};

void AddDetectorOptions(CLI::App* calibrate, CalibrateOptions& o) {
  perception::TagDetectorParams& det = o.detector;
  calibrate
      ->add_option("--decimate", det.decimate,
                   "Detector quad decimation (>= 1; 0 = automatic by image size)")
      ->capture_default_str();
  calibrate->add_option("--blur", det.blur, "Detector Gaussian blur sigma, px (< 0 = automatic)")
      ->capture_default_str();
  calibrate->add_option("--threads", det.threads, "Detector threads")->capture_default_str();
  calibrate->add_option("--refine-edges", det.refine_edges, "Detector edge refinement (true/false)")
      ->capture_default_str();
  calibrate
      ->add_option("--max-hamming", det.max_hamming, "Reject detections with more corrected bits")
      ->check(CLI::Range(0, 3))
      ->capture_default_str();
  calibrate
      ->add_option("--min-decision-margin", det.min_decision_margin,
                   "Reject detections with a lower decision margin")
      ->capture_default_str();
  calibrate->add_flag("--reject-weak", o.reject_weak,
                      "Strict: no corrected bits and decision margin >= 40");
}

int RunCalibrate(CalibrateOptions& o) {
  perception::TagDetectorParams& det = o.detector;
  if (o.reject_weak) det.max_hamming = 0, det.min_decision_margin = 40;
  const auto board = pipeline::ReadBoard(o.board);
  det.family = board.family;
  const auto gray = pipeline::ReadGrayImage(o.image);
  const auto camera =
      pipeline::ReadIntrinsics(o.intrinsics, Eigen::Vector2i(gray.width, gray.height));
  const std::optional<core::Pose> X_RC = pipeline::ReadRobotBase(o.cell);
  const perception::TagDetector detector(det);
  const auto detections = detector.Detect(gray);
  const auto c = perception::CalibrateCell(detections, board, camera);
  nlohmann::json j = pipeline::CalibrationToJson(c, X_RC);
  j["detections"] = {{"accepted", detections.tags.size()}, {"rejected", detections.rejected}};
  j["detector"] = {{"decimate", det.decimate},
                   {"blur", det.blur},
                   {"refine_edges", det.refine_edges},
                   {"max_hamming", det.max_hamming},
                   {"min_decision_margin", det.min_decision_margin}};
  datasets::WriteJsonFile(o.out, j);
  if (!c.solved) {
    std::printf("calibration failed: %s (wrote %s)\n", c.reason.c_str(), o.out.c_str());
    return kExitNoGrasp;
  }
  const Eigen::Vector3d t = c.X_CK.translation();
  std::printf(
      "camera at (%.4f, %.4f, %.4f) m in the cell, %zu tags, RMS %.3f px, sigma %.2f mm%s\n", t.x(),
      t.y(), t.z(), c.tags_used.size(), c.rms_px, 1e3 * c.position_sigma.norm(),
      c.reliable ? "" : " -- UNRELIABLE");
  if (!c.reliable) std::printf("  reason: %s\n", c.reason.c_str());
  std::printf("  wrote %s\n", o.out.c_str());
  return c.reliable ? kExitOk : kExitNoGrasp;
}

}  // namespace

Command AddCalibrate(CLI::App& app) {
  auto o = std::make_shared<CalibrateOptions>();
  auto* calibrate =
      app.add_subcommand("calibrate", "The camera's pose in the cell (X_CK) from one tag image");
  calibrate->footer(kExitCodes);
  calibrate->add_option("--image", o->image, "Grey image of the board")->required();
  calibrate->add_option("--board", o->board, "board.json, or a generated scene_cell.json")
      ->required();
  calibrate
      ->add_option("--intrinsics", o->intrinsics,
                   "camera.json, BOP scene_camera.json or calibration.json")
      ->required();
  calibrate->add_option("--out", o->out, "calibration.json to write")->required();
  calibrate->add_option("--cell", o->cell, "Cell config JSON with the robot base X_RC (4x4)");
  AddDetectorOptions(calibrate, *o);
  return {calibrate, [o] { return RunCalibrate(*o); }};
}

}  // namespace stablegrasp::cli
