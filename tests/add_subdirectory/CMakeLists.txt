# A downstream project that vendors engram's source tree with add_subdirectory.
cmake_minimum_required(VERSION 3.16)
project(EngramSubdirectoryConsumer LANGUAGES CXX)

if(NOT ENGRAM_SOURCE_DIR)
  message(FATAL_ERROR "Pass -DENGRAM_SOURCE_DIR=<path of the engram source tree>")
endif()
add_subdirectory(${ENGRAM_SOURCE_DIR} engram)
if(ENGRAM_BUILD_TESTS OR ENGRAM_BUILD_EXAMPLES OR ENGRAM_INSTALL)
  message(FATAL_ERROR "engram as a subproject must not build its tests, examples or install rules by default")
endif()

add_executable(engram_consumer ${ENGRAM_SOURCE_DIR}/tests/find_package/main.cpp)
target_link_libraries(engram_consumer PRIVATE engram::engram engram::sim)
