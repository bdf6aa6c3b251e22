stablegrasp_library(pipeline
  SOURCES plan_job.cc grasp_json.cc figures.cc paper_table.cc generate.cc calibration_io.cc calibration_eval.cc batch.cc cell_frame.cc localization.cc localize.cc segment.cc run.cc run_scene.cc object_grasp.cc grasp_verification.cc merge.cc report.cc
  PUBLIC_DEPS stablegrasp::datasets stablegrasp::simulation stablegrasp::perception stablegrasp::registration stablegrasp::grasp stablegrasp::evaluation nlohmann_json::nlohmann_json
  PRIVATE_DEPS opencv::core opencv::imgproc opencv::imgcodecs ZLIB::ZLIB)

# One file per command (pipeline/cli/*.cc); main.cc wires them.
add_executable(stablegrasp cli/main.cc cli/command.cc cli/dataset_options.cc cli/run_options.cc
  cli/plan.cc cli/table1.cc cli/product.cc cli/generate.cc cli/board.cc cli/calibrate.cc
  cli/calibrate_intrinsics.cc cli/calibration_report.cc cli/localize.cc cli/evaluate.cc
  cli/segment.cc cli/run.cc cli/demo.cc cli/merge.cc cli/report.cc)
target_link_libraries(stablegrasp PRIVATE stablegrasp::pipeline CLI11::CLI11)
# The version in --version and in the dataset commands' fingerprints (resume, merge).
target_compile_definitions(stablegrasp PRIVATE STABLEGRASP_VERSION="${PROJECT_VERSION}")
stablegrasp_warnings(stablegrasp)
