# libFuzzer targets (STABLEGRASP_FUZZ=ON, clang): the readers of outside input. Each is also a
# ctest labelled `fuzz` that runs it for a fixed number of inputs from seed 1 (scripts/fuzz.sh,
# about 15 s each), at most STABLEGRASP_FUZZ_MAX_SECONDS, from a copy of its seed corpus
# (tests/fuzz/corpus/<target>/), so what it finds is not added to the checked-in seeds.
set(STABLEGRASP_FUZZ_MAX_SECONDS 120 CACHE STRING "Most seconds per fuzz target in ctest")
foreach(target fuzz_mesh fuzz_bop_json fuzz_png fuzz_scene fuzz_results)
  add_executable(${target} ${target}.cc)
  target_link_libraries(${target} PRIVATE stablegrasp::simulation)
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  stablegrasp_warnings(${target})
  add_test(NAME ${target}
           COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/fuzz.sh run ${target} ${STABLEGRASP_FUZZ_MAX_SECONDS}
                   $<TARGET_FILE:${target}>)
  set_tests_properties(${target} PROPERTIES LABELS fuzz TIMEOUT 600)
endforeach()
# The set-up readers live in pipeline/, whose library pulls in PCL; the target compiles just
# their source, so the fuzz build stays free of PCL. The results' readers are evaluation's.
target_sources(fuzz_results PRIVATE ${PROJECT_SOURCE_DIR}/pipeline/calibration_io.cc)
target_link_libraries(fuzz_results PRIVATE stablegrasp::evaluation opencv::core opencv::imgcodecs
                                           ZLIB::ZLIB)
