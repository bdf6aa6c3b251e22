stablegrasp_library(geometry
  SOURCES mesh_topology.cc mass_properties.cc surface_nodes.cc convex_hull.cc resting_poses.cc
          raycaster.cc model.cc primitives.cc
  PUBLIC_DEPS stablegrasp::core
  PRIVATE_DEPS embree Qhull::qhullcpp Qhull::qhull_r)
# qhull's C++ headers (2020.2) do not compile as C++20.
set_source_files_properties(convex_hull.cc PROPERTIES COMPILE_OPTIONS "-std=c++17")
