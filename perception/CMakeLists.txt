stablegrasp_library(perception
  SOURCES tag_detection.cc cell_calibration.cc intrinsics_calibration.cc point_cloud.cc segmentation.cc sensor_profile.cc
          depth_grid.cc support_plane.cc crease_surfaces.cc convex_segments.cc lccp_segments.cc emit_clusters.cc
          support_relations.cc image_edges.cc
  PUBLIC_DEPS stablegrasp::datasets
  PRIVATE_DEPS apriltag::apriltag apriltag::apriltag-utils opencv::core opencv::imgproc opencv::calib3d
               pcl_common pcl_search pcl_kdtree pcl_sample_consensus pcl_segmentation pcl_features pcl_octree)
# PCL's headers are noisy under our warnings; they are third-party.
target_include_directories(perception SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
# The depth smoothing's branch-free loops vectorise only when comparisons may not trap (no
# change to any result: nothing here traps on floating-point exceptions).
set_source_files_properties(depth_grid.cc PROPERTIES COMPILE_OPTIONS -fno-trapping-math)
