# Evaluation: what inference wrote, against the ground truth (pose errors, grasps at the truth,
# segmentation, regression gates). It reads the truth; the inference libraries never link it.
stablegrasp_library(evaluation
  SOURCES pose_errors.cc poses.cc grasps.cc run_truth.cc segmentation.cc gates.cc
  PUBLIC_DEPS stablegrasp::datasets stablegrasp::geometry stablegrasp::grasp nlohmann_json::nlohmann_json)
