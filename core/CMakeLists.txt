stablegrasp_library(core SOURCES error.cc random.cc PUBLIC_DEPS Eigen3::Eigen)
