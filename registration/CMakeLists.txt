stablegrasp_library(registration
  SOURCES model_library.cc prior_registration.cc
  PUBLIC_DEPS stablegrasp::perception stablegrasp::datasets)
