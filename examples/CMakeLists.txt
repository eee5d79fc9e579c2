# Example executables. Builds in-tree (from the top-level project) or standalone against an
# installed package: cmake -S examples -B build-examples -DCMAKE_PREFIX_PATH=<prefix>.
cmake_minimum_required(VERSION 3.16)
project(EngramExamples LANGUAGES CXX)

if(NOT TARGET engram::engram)
  find_package(Engram 0.1 REQUIRED)
endif()
# The tools' command lines and JSON output (Debian: libcli11-dev, nlohmann-json3-dev). Tools
# only: the library itself depends on neither.
find_package(CLI11 2.1 CONFIG REQUIRED)
find_package(nlohmann_json 3.11 CONFIG REQUIRED)

# engram_tools: what the tools share (flags, the options table as flags, JSON, progress).
add_library(engram_tools STATIC common/command_line.cpp common/tool_output.cpp)
target_include_directories(engram_tools PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/common")
target_link_libraries(engram_tools PUBLIC engram::engram CLI11::CLI11 nlohmann_json::nlohmann_json)
if(TARGET engram_project_options)
  target_link_libraries(engram_tools PRIVATE engram_project_options)
endif()

# engram_add_example(<folder> <executable>) builds examples/<folder>/main.cpp.
function(engram_add_example folder executable)
  add_executable(${executable} ${folder}/main.cpp)
  target_link_libraries(${executable} PRIVATE engram::engram engram_tools)
  if(TARGET engram_project_options)
    target_link_libraries(${executable} PRIVATE engram_project_options)
  endif()
endfunction()

engram_add_example(inspect engram-inspect)
engram_add_example(loop_closure_images engram-lcd)
engram_add_example(benchmark_lcd engram-benchmark-lcd)
engram_add_example(register engram-register)
engram_add_example(pose_graph engram-optimize)
engram_add_example(eval engram-eval)
engram_add_example(report engram-report)
engram_add_example(mapping engram-map)
engram_add_example(sim engram-sim)
engram_add_example(experiments engram-experiments)
target_link_libraries(engram-sim PRIVATE engram::sim)
add_subdirectory(benchmark_registration)
target_sources(engram-map PRIVATE mapping/sessions.cpp mapping/map_run.cpp)
target_sources(engram-eval PRIVATE eval/commands.cpp)
target_sources(engram-lcd PRIVATE loop_closure_images/lcd_run.cpp)
target_sources(engram-experiments PRIVATE experiments/experiments_run.cpp)
target_sources(engram-register PRIVATE register/register_run.cpp)
target_sources(engram-inspect PRIVATE inspect/inspect_run.cpp)
target_sources(engram-benchmark-lcd PRIVATE benchmark_lcd/lcd_benchmark.cpp)
