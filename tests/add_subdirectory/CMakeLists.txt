# A downstream project that vendors engram's source tree with add_subdirectory.
#
# The package test (add_subdirectory_consumer) only configures this project: compiling the whole
# library a second time would cost CI more than a quarter of its time, and what differs between a
# subproject and the top-level build is decided at configure time (the options' defaults, the
# targets and their aliases, paths written from CMAKE_SOURCE_DIR instead of PROJECT_SOURCE_DIR),
# which the checks below catch. `cmake --build` on the same folder builds the consumer for real.
cmake_minimum_required(VERSION 3.16)
project(EngramSubdirectoryConsumer LANGUAGES CXX)

if(NOT ENGRAM_SOURCE_DIR)
  message(FATAL_ERROR "Pass -DENGRAM_SOURCE_DIR=<path of the engram source tree>")
endif()
add_subdirectory(${ENGRAM_SOURCE_DIR} engram)
if(ENGRAM_BUILD_TESTS OR ENGRAM_BUILD_EXAMPLES OR ENGRAM_INSTALL)
  message(FATAL_ERROR "engram as a subproject must not build its tests, examples or install rules by default")
endif()

# Every source file and include directory of a target exists once engram is configured as a
# subproject (generated headers included): a path built from the wrong root fails here, by name.
function(check_target_paths target)
  if(NOT TARGET ${target})
    message(FATAL_ERROR "engram as a subproject does not define the target ${target}")
  endif()
  get_target_property(source_dir ${target} SOURCE_DIR)
  get_target_property(sources ${target} SOURCES)
  foreach(source IN LISTS sources)
    if(NOT IS_ABSOLUTE "${source}")
      set(source "${source_dir}/${source}")
    endif()
    if(NOT EXISTS "${source}")
      message(FATAL_ERROR "${target}: source file ${source} does not exist")
    endif()
  endforeach()
  foreach(property IN ITEMS INCLUDE_DIRECTORIES INTERFACE_INCLUDE_DIRECTORIES)
    get_target_property(directories ${target} ${property})
    if(NOT directories)
      continue()
    endif()
    foreach(directory IN LISTS directories)
      if(directory MATCHES "^\\$<INSTALL_INTERFACE:")
        continue()
      endif()
      string(REGEX REPLACE "^\\$<BUILD_INTERFACE:(.*)>$" "\\1" directory "${directory}")
      if(directory MATCHES "^\\$<" OR NOT IS_DIRECTORY "${directory}")
        message(FATAL_ERROR "${target}: ${property} names '${directory}', which is not a folder")
      endif()
    endforeach()
  endforeach()
endfunction()

foreach(alias IN ITEMS engram::engram engram::sim)
  get_target_property(aliased ${alias} ALIASED_TARGET)
  if(NOT aliased)
    message(FATAL_ERROR "${alias} is not an alias target of engram's")
  endif()
  check_target_paths(${aliased})
endforeach()
foreach(header IN ITEMS engram/version.hpp engram/export.hpp engram/sim/export.hpp)
  if(NOT EXISTS "${CMAKE_CURRENT_BINARY_DIR}/engram/include/${header}")
    message(FATAL_ERROR "the generated header ${header} is not in engram's build folder")
  endif()
endforeach()

add_executable(engram_consumer ${ENGRAM_SOURCE_DIR}/tests/find_package/main.cpp)
target_link_libraries(engram_consumer PRIVATE engram::engram engram::sim)
