# The simulator: products, scene composer, rendering and sensor noise. Only the generator and
# the tests use it; the inference libraries must not link it (stablegrasp_no_simulator).
stablegrasp_library(simulation
  SOURCES products.cc scene.cc sensor_noise.cc
  PUBLIC_DEPS stablegrasp::datasets stablegrasp::geometry)
