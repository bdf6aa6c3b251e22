stablegrasp_library(datasets
  SOURCES mesh_io.cc mesh_topology.cc mass_properties.cc surface_nodes.cc products.cc
  PUBLIC_DEPS stablegrasp::core
  PRIVATE_DEPS assimp::assimp)
