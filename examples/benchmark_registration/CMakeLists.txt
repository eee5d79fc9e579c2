# engram-benchmark-registration: ICP accuracy on real laser logs and ICP / RANSAC speed.
# The pairing of the CARMEN logs is shared with the real-data test (tests/testing/), so this
# folder has its own target instead of engram_add_example.
add_executable(engram-benchmark-registration main.cpp registration_benchmark.cpp)
target_include_directories(engram-benchmark-registration PRIVATE
  "${CMAKE_CURRENT_SOURCE_DIR}/../../tests/testing")
target_link_libraries(engram-benchmark-registration PRIVATE engram::engram engram_tools)
if(TARGET engram_project_options)
  target_link_libraries(engram-benchmark-registration PRIVATE engram_project_options)
endif()
