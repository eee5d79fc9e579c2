# A downstream project, as a user writes it: find the installed package and link engram::engram
# and the simulator component, engram::sim.
cmake_minimum_required(VERSION 3.16)
project(EngramConsumer LANGUAGES CXX)

find_package(Engram 0.1 REQUIRED COMPONENTS sim)
if(ENGRAM_EXPECTED_DIR AND NOT Engram_DIR MATCHES "^${ENGRAM_EXPECTED_DIR}")
  message(FATAL_ERROR "Engram found in ${Engram_DIR}, expected under ${ENGRAM_EXPECTED_DIR}")
endif()

add_executable(engram_consumer main.cpp)
target_link_libraries(engram_consumer PRIVATE engram::engram engram::sim)
