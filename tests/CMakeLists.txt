find_package(GTest REQUIRED)
include(GoogleTest)

# A test program of SOURCES linked to LIBS (default: everything, through stablegrasp::pipeline);
# its tests are labelled with its name (scripts/sanitize.sh runs two programs by label).
function(stablegrasp_test name)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  # The path of the CLI for the tests that run it; naming the target in a property also makes
  # the test program depend on it, so a program with its own LIBS goes without.
  set(env "STABLEGRASP_BIN=$<TARGET_FILE:stablegrasp>")
  if(NOT ARG_LIBS)
    set(ARG_LIBS stablegrasp::pipeline Qhull::qhullcpp Qhull::qhull_r glpk_imported)
  else()
    set(env "STABLEGRASP_BIN=")
  endif()
  add_executable(${name} ${ARG_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE STABLEGRASP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  stablegrasp_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${name} ENVIRONMENT "${env}")
endfunction()

# These two need no PCL: the sanitizer run in CI builds only them (scripts/sanitize.sh).
stablegrasp_test(core_test core/polygon2d_test.cc core/camera_test.cc LIBS stablegrasp::core)
stablegrasp_test(datasets_test datasets/mesh_io_test.cc datasets/mass_properties_test.cc datasets/surface_nodes_test.cc
                 datasets/scene_test.cc datasets/bop_test.cc datasets/limits_test.cc datasets/fuzz_regressions_test.cc
                 datasets/polygon_files_test.cc
                 LIBS stablegrasp::simulation)
target_link_libraries(datasets_test PRIVATE apriltag::apriltag apriltag::apriltag-utils assimp::assimp)
stablegrasp_test(perception_test perception/cell_calibration_test.cc perception/segmentation_test.cc
                 perception/convex_segments_test.cc)
stablegrasp_test(registration_test registration/prior_registration_test.cc)
stablegrasp_test(grasp_test grasp/support_polygon_test.cc grasp/force_closure_test.cc grasp/wrench_hull_test.cc
                 grasp/finger_forces_test.cc grasp/planner_test.cc grasp/accessibility_test.cc
                 grasp/landing_test.cc grasp/footprint_test.cc
                 grasp/depth_clearance_test.cc grasp/optimum_test.cc)
stablegrasp_test(pipeline_test pipeline/grasp_json_test.cc pipeline/grasp_eval_test.cc pipeline/cli_test.cc pipeline/generate_test.cc
                 pipeline/calibrate_cli_test.cc pipeline/localize_cli_test.cc pipeline/run_cli_test.cc
                 pipeline/segment_test.cc pipeline/exit_codes_test.cc pipeline/batch_test.cc
                 pipeline/slurm_test.cc pipeline/report_test.cc pipeline/pose_errors_test.cc
                 regression/regression_test.cc)
add_dependencies(pipeline_test stablegrasp)
target_link_libraries(pipeline_test PRIVATE opencv::core opencv::imgcodecs)  # writes a bad depth PNG

if(STABLEGRASP_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
