// libFuzzer target: the JSON readers of the cell's set-up files and of our own results, which
// users edit, copy and feed back: a board file (`board`), a calibration (`calibrate`'s output,
// `--calibration`), a cell config (`--cell`, the robot base X_RC), an intrinsics file, and a run
// scene JSON's object (the planned grasp and its evaluation at the truth, read by `evaluate`,
// `merge` and `--resume`). The first byte picks the reader.
#include <cstdint>
#include <filesystem>

#include "core/error.h"
#include "datasets/json_io.h"
#include "pipeline/calibration_io.h"
#include "evaluation/grasps.h"
#include "tests/fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace stablegrasp;
  if (size < 1) return 0;
  const auto file = fuzz::Scratch() / "file.json";
  fuzz::WriteFile(file, data + 1, size - 1);
  const std::string path = file.string();
  try {
    switch (data[0] % 5) {
      case 0:
        pipeline::ReadBoard(path);
        break;
      case 1:
        pipeline::ReadCalibration(path);
        break;
      case 2:
        pipeline::ReadRobotBase(path);
        break;
      case 3:
        pipeline::ReadIntrinsics(path, Eigen::Vector2i(64, 48), 0);
        break;
      default: {
        const nlohmann::json scene = datasets::ReadJsonFile(path);
        if (!scene.is_object() || !scene.contains("objects") || !scene.at("objects").is_array())
          break;
        for (const nlohmann::json& o : scene.at("objects")) {
          evaluation::PlannedGraspFromJson(o);
          if (o.is_object() && o.contains("at_truth"))
            evaluation::GraspAtTruthFromJson(o.at("at_truth"));
        }
      }
    }
  } catch (const core::InputError&) {
  }
  return 0;
}
