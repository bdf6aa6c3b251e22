stablegrasp_library(datasets
  SOURCES limits.cc mesh_io.cc polygon_files.cc mesh_topology.cc mass_properties.cc surface_nodes.cc products.cc convex_hull.cc resting_poses.cc
          raycaster.cc tag_board.cc sensor_noise.cc scene.cc bop.cc json_io.cc
  PUBLIC_DEPS stablegrasp::core nlohmann_json::nlohmann_json
  PRIVATE_DEPS assimp::assimp embree apriltag::apriltag apriltag::apriltag-utils Qhull::qhullcpp Qhull::qhull_r 
               opencv::core opencv::imgcodecs)
# qhull's C++ headers (2020.2) do not compile as C++20.
set_source_files_properties(convex_hull.cc PROPERTIES COMPILE_OPTIONS "-std=c++17")
