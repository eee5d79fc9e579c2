find_package(GTest REQUIRED)
include(GoogleTest)

set(ENGRAM_DEFAULT_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Shared real data read by the tests when ENGRAM_DATA_DIR is not set")

# Shared fixtures: data-folder lookup, temporary folders, mutated copies of files.
add_library(engram_testing STATIC testing/test_data.cpp testing/mutation.cpp)
target_include_directories(engram_testing PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/testing")
target_compile_definitions(engram_testing PRIVATE
  ENGRAM_DEFAULT_DATA_DIR="${ENGRAM_DEFAULT_DATA_DIR}")
target_link_libraries(engram_testing PUBLIC GTest::gtest PRIVATE engram_project_options)
# Its headers use std::filesystem; g++ 12 defaults to C++17, clang 14 to C++14.
target_compile_features(engram_testing PUBLIC cxx_std_17)

# engram_add_test(<module> <unit> [LABEL <label>] [END_TO_END <gtest filter>]
#                 [LIBRARIES <library>...])
# builds tests/<module>/<unit>_test.cpp into engram_<unit>_test, linked with engram, the test
# fixtures and the LIBRARIES. LABEL defaults to unit: run in the Release and the sanitizer
# passes. end_to_end runs once, in the Release pass: long real-data tests that would take
# minutes under the sanitizers. END_TO_END labels only the tests its gtest filter selects
# ("Suite.*:Other.Test", positive patterns only) end_to_end, the others of the file staying unit.
function(engram_add_test module unit)
  cmake_parse_arguments(PARSE_ARGV 2 test "" "LABEL;END_TO_END" "LIBRARIES")
  if(NOT test_LABEL)
    set(test_LABEL unit)
  endif()
  # The sanitizer pass runs the unit label only: compiling the rest there is CI time for nothing.
  if(ENGRAM_SANITIZE AND NOT test_LABEL STREQUAL "unit")
    return()
  endif()
  set(target engram_${unit}_test)
  add_executable(${target} ${module}/${unit}_test.cpp)
  # Private headers of the module under test (e.g. src/io/text_fields.hpp), and of the library
  # by module path ("internal/line_reader.hpp", "local_map/local_map.hpp").
  target_include_directories(${target} PRIVATE "${PROJECT_SOURCE_DIR}/src/${module}"
                                               "${PROJECT_SOURCE_DIR}/src")
  target_link_libraries(${target} PRIVATE engram::engram engram_testing GTest::gtest_main
                                          engram_project_options ${test_LIBRARIES})
  # Test names start with the module ("storage.StorageBackendTest/...") so that
  # `ctest -R '^storage\.'` runs one module; a second label cannot be passed through
  # gtest_discover_tests' PROPERTIES (its list is flattened), hence the prefix.
  set(discovery DISCOVERY_TIMEOUT 60 TEST_PREFIX "${module}.")
  if(test_END_TO_END AND NOT CMAKE_VERSION VERSION_LESS 3.22)  # TEST_FILTER came in 3.22
    gtest_discover_tests(${target} ${discovery} TEST_FILTER "-${test_END_TO_END}"
                         PROPERTIES LABELS ${test_LABEL})
    gtest_discover_tests(${target} ${discovery} TEST_FILTER "${test_END_TO_END}"
                         PROPERTIES LABELS end_to_end)
  else()
    gtest_discover_tests(${target} ${discovery} PROPERTIES LABELS ${test_LABEL})
  endif()
endfunction()

engram_add_test(core check)
engram_add_test(core link)
engram_add_test(core log)
engram_add_test(core pose_graph)
engram_add_test(core sensor_data)
engram_add_test(core transform)
# The real logs, and their mutated copies, take minutes under the sanitizers.
engram_add_test(io carmen LIBRARIES ZLIB::ZLIB  # writes gzip fixtures
                END_TO_END "CarmenRealData.*:CarmenMutation.MutatedRealFilesSucceedOrThrowEngramError")
engram_add_test(io image_sequence)
engram_add_test(io line_reader LIBRARIES ZLIB::ZLIB BZip2::BZip2)  # writes compressed fixtures
engram_add_test(io loop_closure_ground_truth)
engram_add_test(io occupancy_grid_io)
engram_add_test(io point_cloud_io)
engram_add_test(io pose_graph_io END_TO_END
  "PoseGraphIo.EveryBenchmarkFileLoadsWithTheDocumentedCountsAndChi2:PoseGraphIo.G2oRoundTripKeepsIdsTranslationsAndInformationExactly")
engram_add_test(io text_fields)
engram_add_test(io trajectory_io END_TO_END "TrajectoryMutation.KittiReaderSurvivesMutatedCopies")
engram_add_test(io tum_rgbd)
engram_add_test(io mutation)
engram_add_test(features feature_extractor)
engram_add_test(dictionary kd_forest_index)
engram_add_test(dictionary nearest_neighbor_index)
engram_add_test(dictionary visual_dictionary)
engram_add_test(storage storage_backend)
engram_add_test(storage sqlite_storage)
engram_add_test(storage async_storage)
engram_add_test(storage stored_graph)
engram_add_test(storage batch_rules)
engram_add_test(memory memory)
engram_add_test(memory long_term_memory)
engram_add_test(memory transfer_budget)
engram_add_test(registration visual_registration)
engram_add_test(registration visual_registration_real LABEL end_to_end)
engram_add_test(registration node_registration)
engram_add_test(graph block_normal_equations)
engram_add_test(graph components)
# The benchmark graphs (tens of thousands of edges) take minutes each under the sanitizers.
engram_add_test(graph gauss_newton END_TO_END
  "OptimizeGaussNewton.Chi2NeverIncreasesAcrossIterations:OptimizeGaussNewton.RealBenchmarksReachTheReferenceOptimum")
engram_add_test(graph optimizer END_TO_END
  "PoseGraphOptimizer.ToroThenLevenbergMarquardtReachesTheBestKnownOptimumOnRealGraphs")
# MIT and Intel from their files' guesses: over 7 minutes under the sanitizers (1.4 s in Release).
engram_add_test(graph toro END_TO_END "OptimizeToro.ReachesTheBasinWhereLevenbergMarquardtAloneStops")
engram_add_test(registration icp)
engram_add_test(registration correlative_scan_matcher)
engram_add_test(registration branch_and_bound_matcher)
engram_add_test(registration correlative_scan_matcher_real LABEL end_to_end)
# A 77 s simulated run under the sanitizers (1 s in Release).
engram_add_test(registration scan_odometry END_TO_END
  "ScanOdometry.TracksAPathFarBetterThanBiasedWheelOdometry")
engram_add_test(registration icp_laser_real LABEL end_to_end)
engram_add_test(loop likelihood)
engram_add_test(loop bayes_filter)
engram_add_test(eval loop_closure_evaluation)
engram_add_test(eval relations)
engram_add_test(eval trajectory_evaluation)
engram_add_test(maps occupancy_grid_builder)
engram_add_test(maps point_cloud_builder)
engram_add_test(rtabmap options_io)
engram_add_test(rtabmap options_doc)
target_compile_definitions(engram_options_doc_test PRIVATE
  ENGRAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
engram_add_test(rtabmap rtabmap)
engram_add_test(rtabmap global_map)
engram_add_test(local_map local_map)
engram_add_test(local_map proximity)
engram_add_test(rtabmap loop_closure_samples END_TO_END
  "LoopClosureSamples.DefaultOptionsCloseTheLoopsWithFullPrecision:LoopClosureSamples.SameInputSameOptionsSameOutput")
engram_add_test(rtabmap loop_closure_verification)
# The samples mapped twice, reopened and killed: real data, minutes under the sanitizers.
engram_add_test(rtabmap persistence LABEL end_to_end)
if(TARGET engram_persistence_test)
  # The process the persistence test kills in the middle of a frame.
  add_executable(engram_crash_writer rtabmap/crash_writer.cpp)
  target_link_libraries(engram_crash_writer PRIVATE engram::engram engram_project_options)
  add_dependencies(engram_persistence_test engram_crash_writer)
  target_compile_definitions(engram_persistence_test PRIVATE
    ENGRAM_CRASH_WRITER="$<TARGET_FILE:engram_crash_writer>")
endif()

# The package as a consumer sees it.
include(package_tests.cmake)


# End to end: the demo's job, engram-inspect over the whole shared data folder, and the
# mapping of simulated sessions.
if(ENGRAM_BUILD_EXAMPLES)
  if(IS_DIRECTORY "${ENGRAM_DEFAULT_DATA_DIR}")
    add_test(NAME inspect_shared_data COMMAND engram-inspect --process "${ENGRAM_DEFAULT_DATA_DIR}")
    set_tests_properties(inspect_shared_data PROPERTIES LABELS "end_to_end")
  else()
    message(STATUS "Shared data not found at ${ENGRAM_DEFAULT_DATA_DIR}: end-to-end test inspect_shared_data skipped")
  endif()
  # engram-sim writes two short sessions that engram-map maps into one database and exports.
  set(map_folder "${CMAKE_CURRENT_BINARY_DIR}/map_simulated_sessions")
  add_test(NAME map_simulated_sessions
           COMMAND sh -c "rm -rf '${map_folder}' && \
             '$<TARGET_FILE:engram-sim>' --sessions 2 --frames 20 --size 160x120 --out '${map_folder}/world' && \
             '$<TARGET_FILE:engram-map>' -q --db '${map_folder}/map.db' --planar true --export '${map_folder}/export' \
               '${map_folder}/world/session_1' '${map_folder}/world/session_2' && \
             test -s '${map_folder}/export/poses.txt' && test -s '${map_folder}/export/graph.g2o' && \
             test -s '${map_folder}/export/occupancy.pgm' && test -s '${map_folder}/export/summary.json' && \
             grep -q '\"sessions\": 2' '${map_folder}/export/summary.json'")
  set_tests_properties(map_simulated_sessions PROPERTIES LABELS "end_to_end")
  # The main job's experiments on a tiny world: every experiment and field in summary.json.
  set(experiments_folder "${CMAKE_CURRENT_BINARY_DIR}/experiments_simulated_sessions")
  add_test(NAME experiments_simulated_sessions
           COMMAND sh -c "rm -rf '${experiments_folder}' && \
             '$<TARGET_FILE:engram-sim>' --sessions 2 --frames 15 --size 160x120 --out '${experiments_folder}/world' && \
             '$<TARGET_FILE:engram-experiments>' --out '${experiments_folder}/out' --planar true \
               --scaled-time-limit-ms auto '${experiments_folder}/world/session_1' '${experiments_folder}/world/session_2' \
               > '${experiments_folder}/table.txt' && \
             grep -q 'multi_session_scaled_t' '${experiments_folder}/table.txt' && \
             for key in independent multi_session multi_session_no_t multi_session_scaled_t sessions \
                 connected_sessions nodes wm_nodes loop_closures_intra loop_closures_inter \
                 false_loop_closures ate_rmse_m max_ms p95_ms time_limit_ms; do \
               grep -q \"\\\"$key\\\"\" '${experiments_folder}/out/summary.json' || exit 1; done && \
             grep -q '\"independent\": {\"sessions\": 2, \"connected_sessions\": 1, \"nodes\": 30' '${experiments_folder}/out/summary.json' && \
             test -s '${experiments_folder}/out/multi_session/map/graph.png'")
  set_tests_properties(experiments_simulated_sessions PROPERTIES LABELS "end_to_end")
  # Laser-only mapping of the Freiburg benchmark's logs: better relations than the wheels.
  foreach(log IN ITEMS "fr079;freiburg-079" "intel;intel")
    list(GET log 0 raw)
    list(GET log 1 corrected)
    set(raw_log "${ENGRAM_DEFAULT_DATA_DIR}/laser/${raw}.clf.bz2")
    set(corrected_log "${ENGRAM_DEFAULT_DATA_DIR}/laser/corrected/${corrected}-corrected.log.gz")
    if(EXISTS "${raw_log}" AND EXISTS "${corrected_log}")
      add_test(NAME map_laser_log_${raw}
               COMMAND sh "${CMAKE_CURRENT_SOURCE_DIR}/rtabmap/map_laser_log.sh"
                       "$<TARGET_FILE:engram-map>" "$<TARGET_FILE:engram-eval>" "${raw_log}"
                       "${corrected_log}" "${CMAKE_CURRENT_BINARY_DIR}/map_laser_log_${raw}")
      set_tests_properties(map_laser_log_${raw} PROPERTIES LABELS "end_to_end")
      if(raw STREQUAL "fr079")
        # From the scans alone (no wheels): still better than the wheels.
        add_test(NAME map_laser_log_${raw}_scans_only
                 COMMAND sh "${CMAKE_CURRENT_SOURCE_DIR}/rtabmap/map_laser_log.sh"
                         "$<TARGET_FILE:engram-map>" "$<TARGET_FILE:engram-eval>" "${raw_log}"
                         "${corrected_log}" "${CMAKE_CURRENT_BINARY_DIR}/map_laser_log_${raw}_scans"
                         scans)
        set_tests_properties(map_laser_log_${raw}_scans_only PROPERTIES LABELS "end_to_end")
      endif()
    else()
      message(STATUS "Laser log ${raw_log} not found: end-to-end test map_laser_log_${raw} skipped")
    endif()
  endforeach()
  set(intel_corrected "${ENGRAM_DEFAULT_DATA_DIR}/laser/corrected/intel-corrected.log.gz")
  set(fr079_raw "${ENGRAM_DEFAULT_DATA_DIR}/laser/fr079.clf.bz2")
  set(csail_raw "${ENGRAM_DEFAULT_DATA_DIR}/laser/mit-csail.clf.bz2")
  if(EXISTS "${intel_corrected}" AND EXISTS "${fr079_raw}" AND EXISTS "${csail_raw}")
    # Relations of one log scored on another's trajectory: refused, naming both files.
    add_test(NAME eval_relations_refuses_another_log
             COMMAND sh -c "! '$<TARGET_FILE:engram-eval>' relations '${intel_corrected}' '${fr079_raw}' \
               2> '${CMAKE_CURRENT_BINARY_DIR}/eval_relations_refused.txt' && \
               grep -q 'violated: at least 95 %' '${CMAKE_CURRENT_BINARY_DIR}/eval_relations_refused.txt' && \
               grep -q 'intel-corrected.log.gz' '${CMAKE_CURRENT_BINARY_DIR}/eval_relations_refused.txt'")
    set_tests_properties(eval_relations_refuses_another_log PROPERTIES LABELS "end_to_end")
    # A log cut into three sessions, each a map of its own from the identity.
    set(split_folder "${CMAKE_CURRENT_BINARY_DIR}/map_laser_log_split")
    add_test(NAME map_laser_log_split
             COMMAND sh -c "rm -rf '${split_folder}' && mkdir -p '${split_folder}' && \
               '$<TARGET_FILE:engram-map>' -q --db '${split_folder}/map.db' --split-at 140,280 \
                 '${csail_raw}' > '${split_folder}/map.txt' && cat '${split_folder}/map.txt' && \
               grep -q ' frames in 3 sessions' '${split_folder}/map.txt' && \
               ! '$<TARGET_FILE:engram-map>' -q --db '${split_folder}/bad.db' --split-at 280,140 '${csail_raw}'")
    set_tests_properties(map_laser_log_split PROPERTIES LABELS "end_to_end")
  endif()
endif()

# engram::sim (a separate library).
engram_add_test(sim floor_plan LIBRARIES engram::sim)
engram_add_test(sim ray_caster LIBRARIES engram::sim)
engram_add_test(sim camera_renderer LIBRARIES engram::sim)
# 800 noisy 100 m runs: minutes under the sanitizers.
engram_add_test(sim trajectory LIBRARIES engram::sim
                END_TO_END "IntegrateOdometry.DriftAfterADistanceDoesNotDependOnTheFrameRate")
engram_add_test(sim world LIBRARIES engram::sim)

# report: figures from a database (the report test makes one with the simulator).
engram_add_test(report plot)
engram_add_test(report report LIBRARIES engram::sim)
# Each test maps a simulated world through process(): 150 to 210 s under ASan+UBSan at -O0
# (2.5 s in Release). Two stay in the sanitizer pass, the refusal of bad frames (validation and
# storage) and the undone join (the loop-closure path); the others run once.
engram_add_test(rtabmap slam LIBRARIES engram::sim END_TO_END
  "SimulatedSlam.AnOdometryResetStartsTheNextMap:SimulatedSlam.AReopenedDatabaseContinuesWithTheNextMapId:SimulatedSlam.AWrongLoopClosureInjectedThroughTheApiIsRejected:SimulatedSlam.LocalizationModeRecognisesPlacesAndAddsNothing:SimulatedSlam.AnInvalidInjectedLoopClosureIsADataErrorNamingIt")
# The first two simulated sessions in full: end to end, too long for the sanitizer pass.
engram_add_test(rtabmap simulated_sessions LABEL end_to_end LIBRARIES engram::sim)
# Laser-only mapping through the facade, on a simulated corridor loop.
# The corridor loop with proximity detection: about 3 minutes under the sanitizers.
engram_add_test(rtabmap laser_only LIBRARIES engram::sim END_TO_END
  "LaserOnly.ProximityLoopClosuresCloseTheLoopsOfTheWheelOdometry:LaserOnly.WithoutProximityTheMapFollowsTheRegisteredOdometry:LaserOnly.ScanLoopClosuresJoinASecondSessionStartedAtAnUnknownPlace")
