stablegrasp_library(registration
  SOURCES ppf.cc model_library.cc model_loader.cc prior_registration.cc coarse_search.cc icp.cc
          render_verification.cc image_refinement.cc touching.cc feature_registration.cc
          several_products.cc
  PUBLIC_DEPS stablegrasp::perception stablegrasp::datasets
  PRIVATE_DEPS pcl_common pcl_search pcl_kdtree pcl_filters pcl_features pcl_registration)
# PCL's headers are noisy under our warnings; they are third-party. Only feature_registration.cc
# includes them (SampleConsensusPrerejective is instantiated there: about 40 s to compile).
target_include_directories(registration SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
# GCC 12 reports Eigen's umeyama (inside PCL's templates) as reading out of bounds at -O2: a known
# false positive of that compiler.
set_source_files_properties(feature_registration.cc PROPERTIES COMPILE_OPTIONS "-Wno-array-bounds")
