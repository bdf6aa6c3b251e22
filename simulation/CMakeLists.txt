# The simulator: products, scene composer, rendering and sensor noise. Only the generator and
# the tests use it; the inference libraries must not link it (stablegrasp_no_simulator).
# Piles settle under Bullet (double precision: Debian's bullet-float64), inside pile.cc only.
find_package(PkgConfig REQUIRED)
pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet-float64)
stablegrasp_library(simulation
  SOURCES pile.cc products.cc scene.cc sensor_noise.cc
  PUBLIC_DEPS stablegrasp::datasets stablegrasp::geometry
  PRIVATE_DEPS PkgConfig::BULLET)
