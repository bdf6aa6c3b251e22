find_package(benchmark REQUIRED)
# One Google Benchmark program per area; never run by ctest (numbers go in the README).
foreach(bench plan_bench render_bench calibration_bench segmentation_bench localize_bench run_bench)
  add_executable(${bench} ${bench}.cc)
  target_link_libraries(${bench} PRIVATE stablegrasp::pipeline benchmark::benchmark)
  target_compile_definitions(${bench} PRIVATE STABLEGRASP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  stablegrasp_warnings(${bench})
endforeach()
