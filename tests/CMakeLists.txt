find_package(GTest REQUIRED)
include(GoogleTest)

function(stablegrasp_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE stablegrasp::pipeline Qhull::qhullcpp Qhull::qhull_r glpk_imported GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE STABLEGRASP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  stablegrasp_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "STABLEGRASP_BIN=$<TARGET_FILE:stablegrasp>")
endfunction()

stablegrasp_test(core_test core/polygon2d_test.cc core/camera_test.cc)
stablegrasp_test(datasets_test datasets/mesh_io_test.cc datasets/mass_properties_test.cc datasets/surface_nodes_test.cc
                 datasets/scene_test.cc datasets/bop_test.cc)
target_link_libraries(datasets_test PRIVATE apriltag::apriltag apriltag::apriltag-utils)
stablegrasp_test(perception_test perception/cell_calibration_test.cc perception/segmentation_test.cc)
stablegrasp_test(registration_test registration/prior_registration_test.cc)
stablegrasp_test(grasp_test grasp/support_polygon_test.cc grasp/force_closure_test.cc grasp/wrench_hull_test.cc
                 grasp/finger_forces_test.cc grasp/planner_test.cc grasp/accessibility_test.cc
                 grasp/landing_test.cc grasp/footprint_test.cc
                 grasp/depth_clearance_test.cc grasp/optimum_test.cc)
stablegrasp_test(pipeline_test pipeline/grasp_json_test.cc pipeline/cli_test.cc pipeline/generate_test.cc
                 pipeline/calibrate_cli_test.cc pipeline/localize_cli_test.cc pipeline/run_cli_test.cc
                 pipeline/segment_test.cc pipeline/exit_codes_test.cc)
add_dependencies(pipeline_test stablegrasp)
target_link_libraries(pipeline_test PRIVATE opencv::core opencv::imgcodecs)  # writes a bad depth PNG

if(STABLEGRASP_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
