#include "pipeline/cell_frame.h"

#include "core/error.h"
#include "perception/segmentation.h"

namespace stablegrasp::pipeline {

using nlohmann::json;

CellFrame PlaneCellFrame(const datasets::SceneView& view, double plane_distance) {
  const perception::PlaneFrame plane =
      perception::EstimatePlaneFrame(view.depth, view.camera, plane_distance);
  core::ThrowInputErrorUnless(plane.found, plane.reason);
  CellFrame out;
  out.X_CK = plane.X_CK;
  out.source = "plane";
  out.report = {{"source", "plane"}, {"plane_inliers", plane.inliers}};
  return out;
}

CellFrame ChooseCellFrame(const datasets::SceneView& view, const CellFrameParams& p) {
  std::string source = p.source;
  if (source == "auto") {
    if (p.calibration)
      source = "calibration";
    else if (view.cell)
      source = "tags";  // a cell with a board calibrates from its tags
    else if (view.X_WK)
      source = "world";
    else
      source = "plane";
  }
  CellFrame out;
  out.source = source;
  if (source == "calibration") {
    core::ThrowInputErrorUnless(p.calibration.has_value(),
                                "--cell-frame calibration needs --calibration FILE");
    const std::string mismatch = view.camera.Mismatch(p.calibration->camera);
    core::ThrowInputErrorUnless(mismatch.empty(), "the calibration '" + p.calibration_path +
                                                      "' was made for another camera (" + mismatch +
                                                      ", calibration vs scene)");
    out.X_CK = p.calibration->X_CK;
    out.report = {{"source", "calibration"},
                  {"file", p.calibration_path},
                  {"reliable", p.calibration->reliable}};
    return out;
  }
  if (source == "tags") {
    core::ThrowInputErrorUnless(!view.gray.data.empty(),
                                "no calibration: the scene has no tag image (gray/ or rgb/); pass "
                                "--calibration or --cell-frame plane");
    core::ThrowInputErrorUnless(view.cell.has_value(),
                                "no calibration: the scene has no board description "
                                "(scene_cell.json); pass --calibration or --cell-frame plane");
    perception::TagDetectorParams dp = p.detector;
    dp.family = view.cell->board.family;
    const perception::TagDetector detector(dp);
    const perception::CellCalibration c =
        perception::CalibrateCell(detector.Detect(view.gray), view.cell->board, view.camera);
    core::ThrowInputErrorUnless(c.solved, "calibration from the tag image failed: " + c.reason);
    out.X_CK = c.X_CK;
    out.report = {{"source", "tags"},
                  {"reliable", c.reliable},
                  {"tags", c.tags_used.size()},
                  {"rms_px", c.rms_px},
                  {"position_sigma_mm", 1e3 * c.position_sigma.norm()}};
    if (!c.reliable) out.report["warning"] = c.reason;
    return out;
  }
  if (source == "world") {
    core::ThrowInputErrorUnless(view.X_WK.has_value(),
                                "--cell-frame world: scene_camera.json gives no cam_R_w2c / "
                                "cam_t_w2c for image " +
                                    std::to_string(view.im_id));
    out.X_CK = *view.X_WK;
    out.report = {{"source", "world"}};
    // A generated scene's world is its true camera pose (generate --world-pose): an oracle.
    if (view.world_is_truth)
      out.report["oracle"] = "the world pose is the generator's true camera pose";
    return out;
  }
  if (source == "plane") return PlaneCellFrame(view, p.plane_distance);
  if (source == "oracle") {
    const auto X_CK = datasets::ReadTrueCameraPose(view.scene_dir);
    core::ThrowInputErrorUnless(
        X_CK.has_value(), "--cell-frame oracle: the scene has no true X_CK (scene_cell.json)");
    out.X_CK = *X_CK;
    out.report = {{"source", "oracle"},
                  {"warning", "the generator's true camera pose: an ablation, not a result"}};
    return out;
  }
  throw core::InputError("unknown --cell-frame '" + p.source + "' (known: " + kCellFrameSources +
                         ")");
}

}  // namespace stablegrasp::pipeline
