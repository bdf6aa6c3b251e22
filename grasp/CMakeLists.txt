stablegrasp_library(grasp
  SOURCES problem.cc support_polygon.cc friction_cone.cc force_closure.cc wrench_hull.cc
          finger_forces.cc evaluator.cc genetic.cc exact_search.cc baseline_search.cc planner.cc
          accessibility.cc landing.cc depth_clearance.cc footprint.cc
  PUBLIC_DEPS stablegrasp::core stablegrasp::datasets
  PRIVATE_DEPS Qhull::qhullcpp Qhull::qhull_r glpk_imported)
# qhull's C++ headers (2020.2) do not compile as C++20 (template-id constructors): this one file is C++17.
set_source_files_properties(wrench_hull.cc PROPERTIES COMPILE_OPTIONS "-std=c++17")
