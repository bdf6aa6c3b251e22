stablegrasp_library(core SOURCES error.cc random.cc polygon2d.cc camera.cc work_clock.cc PUBLIC_DEPS Eigen3::Eigen)
