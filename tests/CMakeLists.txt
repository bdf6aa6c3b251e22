find_package(GTest REQUIRED)
include(GoogleTest)

# A test program of SOURCES linked to LIBS (default: everything, through stablegrasp::pipeline);
# its tests are labelled with its LEVEL: unit (a library's behaviour; unit-sanitized for the
# programs without PCL that scripts/sanitize.sh builds and runs), cli (the stablegrasp command),
# regression (numbers on generated datasets); the fuzz targets are labelled fuzz (tests/fuzz/).
# `ctest -L unit` runs both kinds of unit test (the label is a regular expression).
function(stablegrasp_test name)
  cmake_parse_arguments(ARG "" "LEVEL" "LIBS" ${ARGN})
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
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${ARG_LEVEL}
                       ENVIRONMENT "${env}")
endfunction()

# These need no PCL: the sanitizer run in CI builds only them (scripts/sanitize.sh).
stablegrasp_test(core_test core/polygon2d_test.cc core/camera_test.cc LIBS stablegrasp::core LEVEL unit-sanitized)
stablegrasp_test(geometry_test geometry/mass_properties_test.cc geometry/surface_nodes_test.cc
                 LIBS stablegrasp::simulation LEVEL unit-sanitized)
stablegrasp_test(datasets_test datasets/mesh_io_test.cc datasets/bop_test.cc datasets/limits_test.cc
                 datasets/fuzz_regressions_test.cc datasets/polygon_files_test.cc
                 LIBS stablegrasp::simulation LEVEL unit-sanitized)
target_link_libraries(datasets_test PRIVATE apriltag::apriltag apriltag::apriltag-utils assimp::assimp)
stablegrasp_test(simulation_test simulation/scene_test.cc simulation/pile_test.cc LIBS stablegrasp::simulation LEVEL unit-sanitized)
target_link_libraries(simulation_test PRIVATE apriltag::apriltag apriltag::apriltag-utils)
stablegrasp_test(perception_test perception/cell_calibration_test.cc perception/segmentation_test.cc
                 perception/convex_segments_test.cc LEVEL unit)
stablegrasp_test(registration_test registration/prior_registration_test.cc registration/icp_test.cc registration/ppf_test.cc
                 registration/several_products_test.cc
                 LEVEL unit)
stablegrasp_test(grasp_test grasp/support_polygon_test.cc grasp/force_closure_test.cc grasp/wrench_hull_test.cc
                 grasp/finger_forces_test.cc grasp/planner_test.cc grasp/accessibility_test.cc
                 grasp/landing_test.cc grasp/footprint_test.cc
                 grasp/depth_clearance_test.cc grasp/optimum_test.cc LEVEL unit)
stablegrasp_test(evaluation_test evaluation/grasps_test.cc evaluation/pose_errors_test.cc LEVEL unit)
stablegrasp_test(pipeline_unit_test pipeline/grasp_json_test.cc pipeline/localization_test.cc LEVEL unit)
stablegrasp_test(pipeline_test pipeline/cli_test.cc pipeline/generate_test.cc
                 pipeline/calibrate_cli_test.cc pipeline/localize_cli_test.cc pipeline/run_cli_test.cc
                 pipeline/segment_test.cc pipeline/exit_codes_test.cc pipeline/batch_test.cc
                 pipeline/slurm_test.cc pipeline/report_test.cc pipeline/readme_test.cc
                 pipeline/budget_test.cc LEVEL cli)
add_dependencies(pipeline_test stablegrasp)
target_link_libraries(pipeline_test PRIVATE opencv::core opencv::imgcodecs)  # writes a bad depth PNG
stablegrasp_test(regression_test regression/regression_test.cc LEVEL regression)
add_dependencies(regression_test stablegrasp)

if(STABLEGRASP_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
