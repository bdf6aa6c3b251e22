stablegrasp_library(perception
  SOURCES tag_detection.cc cell_calibration.cc intrinsics_calibration.cc
  PUBLIC_DEPS stablegrasp::datasets
  PRIVATE_DEPS apriltag::apriltag apriltag::apriltag-utils opencv::core opencv::calib3d)
