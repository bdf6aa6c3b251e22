stablegrasp_library(datasets
  SOURCES limits.cc mesh_io.cc polygon_files.cc tag_board.cc bop.cc json_io.cc label_png.cc
  PUBLIC_DEPS stablegrasp::core stablegrasp::geometry nlohmann_json::nlohmann_json
  PRIVATE_DEPS assimp::assimp apriltag::apriltag apriltag::apriltag-utils opencv::core opencv::imgcodecs)
