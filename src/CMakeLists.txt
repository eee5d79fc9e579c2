# The engram library. Sources are listed per module, in dependency order.
add_library(engram)
add_library(engram::engram ALIAS engram)

target_sources(engram PRIVATE
  # internal: helpers shared by several modules (src/internal, never installed)
  internal/line_reader.cpp
  # core
  core/check.cpp
  core/errors.cpp
  core/link.cpp
  core/log.cpp
  core/pose_graph.cpp
  core/sensor_data.cpp
  core/transform.cpp
  # io
  io/carmen.cpp
  io/image_sequence.cpp
  io/loop_closure_ground_truth.cpp
  io/occupancy_grid_io.cpp
  io/point_cloud_io.cpp
  io/pose_graph_io.cpp
  io/relations_io.cpp
  io/g2o_format.cpp
  io/toro_format.cpp
  io/text_fields.cpp
  io/trajectory_io.cpp
  io/tum_rgbd.cpp
  # features
  features/feature_extractor.cpp
  # dictionary
  dictionary/kd_forest_index.cpp
  dictionary/nearest_neighbor_index.cpp
  dictionary/visual_dictionary.cpp
  # storage
  storage/storage.cpp
  storage/batch_rules.cpp
  storage/open_storage.cpp
  storage/sqlite_codec.cpp
  storage/sqlite_database.cpp
  storage/sqlite_schema.cpp
  storage/sqlite_statistics.cpp
  storage/sqlite_storage.cpp
  storage/async_storage.cpp
  storage/stored_graph.cpp
  # memory
  memory/long_term_memory.cpp
  memory/memory.cpp
  memory/transfer_budget.cpp
  # registration
  registration/node_registration.cpp
  registration/pnp_registration.cpp
  registration/registration_result.cpp
  registration/visual_registration.cpp
  registration/icp_2d.cpp
  registration/correlative_scan_matcher.cpp
  registration/correlation_grid.cpp
  registration/branch_and_bound_matcher.cpp
  registration/scan_submap.cpp
  registration/scan_odometry.cpp
  registration/point_kd_tree_2d.cpp
  # graph
  graph/components.cpp
  graph/gauss_newton.cpp
  graph/global_graph.cpp
  graph/graph_checks.cpp
  graph/graph_terms.cpp
  graph/optimizer.cpp
  graph/spanning_tree.cpp
  graph/toro.cpp
  graph/toro_2d.cpp
  graph/toro_3d.cpp
  # loop
  loop/bayes_filter.cpp
  loop/likelihood.cpp
  # eval
  eval/loop_closure_evaluation.cpp
  eval/relations.cpp
  eval/trajectory_evaluation.cpp
  # maps
  maps/occupancy_grid_builder.cpp
  maps/point_cloud_builder.cpp
  # report
  report/plot.cpp
  report/report.cpp
  report/report_figures.cpp
  report/summary_format.cpp
  # local_map
  local_map/local_map_options.cpp
  local_map/local_map.cpp
  local_map/session_join.cpp
  local_map/proximity.cpp
  # facade
  rtabmap/options_io.cpp
  rtabmap/node_geometry.cpp
  rtabmap/place_recognition.cpp
  rtabmap/loop_closure_acceptor.cpp
  rtabmap/scan_matcher.cpp
  rtabmap/scan_loop_search.cpp
  rtabmap/localization.cpp
  rtabmap/stages.cpp
  rtabmap/rtabmap.cpp)

configure_file("${PROJECT_SOURCE_DIR}/cmake/version.hpp.in"
               "${PROJECT_BINARY_DIR}/include/engram/version.hpp" @ONLY)
include(GenerateExportHeader)
generate_export_header(engram
  BASE_NAME ENGRAM
  EXPORT_FILE_NAME "${PROJECT_BINARY_DIR}/include/engram/export.hpp")

target_include_directories(engram
  PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
    $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE
    # Private headers by module path ("internal/line_reader.hpp", "local_map/local_map.hpp").
    "${CMAKE_CURRENT_SOURCE_DIR}")
target_compile_features(engram PUBLIC cxx_std_17)
set_target_properties(engram PROPERTIES
  CXX_EXTENSIONS OFF
  VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}
  EXPORT_NAME engram)

target_link_libraries(engram
  PUBLIC
    Eigen3::Eigen
    opencv_core opencv_imgproc opencv_imgcodecs opencv_features2d opencv_flann opencv_calib3d
    opencv_videoio
  PRIVATE
    $<BUILD_INTERFACE:engram_project_options>
    SQLite::SQLite3
    FLANN::FLANN
    ZLIB::ZLIB
    BZip2::BZip2)

# engram::sim: the simulated multi-session world (issue 7). A separate library: the engram
# library does not depend on it.
add_library(engram_sim
  sim/floor_plan.cpp
  sim/ray_caster.cpp
  sim/camera_renderer.cpp
  sim/trajectory.cpp
  sim/random.cpp
  sim/world.cpp)
add_library(engram::sim ALIAS engram_sim)
generate_export_header(engram_sim
  BASE_NAME ENGRAM_SIM
  EXPORT_FILE_NAME "${PROJECT_BINARY_DIR}/include/engram/sim/export.hpp")
target_compile_features(engram_sim PUBLIC cxx_std_17)
set_target_properties(engram_sim PROPERTIES
  CXX_EXTENSIONS OFF
  VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}
  EXPORT_NAME sim)
target_link_libraries(engram_sim PUBLIC engram PRIVATE $<BUILD_INTERFACE:engram_project_options>)
