find_package(benchmark REQUIRED)
add_executable(plan_bench plan_bench.cc)
target_link_libraries(plan_bench PRIVATE stablegrasp::pipeline benchmark::benchmark)
stablegrasp_warnings(plan_bench)
