find_package(benchmark REQUIRED)
# One Google Benchmark program per area; never run by ctest (numbers go in the README).
foreach(bench plan_bench render_bench calibration_bench segmentation_bench localize_bench run_bench)
  add_executable(${bench} ${bench}.cc)
  target_link_libraries(${bench} PRIVATE stablegrasp::pipeline benchmark::benchmark)
  target_compile_definitions(${bench} PRIVATE STABLEGRASP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  stablegrasp_warnings(${bench})
endforeach()
# plan_bench times the closure LP against GLPK through the tests' reference.
target_include_directories(plan_bench PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(plan_bench PRIVATE glpk_imported)
