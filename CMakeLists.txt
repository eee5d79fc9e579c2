cmake_minimum_required(VERSION 3.16)

# The one version source: project(VERSION) feeds engram/version.hpp and the package version file.
project(Engram VERSION 0.1.0 LANGUAGES CXX)

if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(ENGRAM_MASTER_PROJECT ON)
else()
  set(ENGRAM_MASTER_PROJECT OFF)
endif()

option(ENGRAM_BUILD_TESTS "Build the unit and end-to-end tests" ${ENGRAM_MASTER_PROJECT})
option(ENGRAM_BUILD_EXAMPLES "Build the example executables" ${ENGRAM_MASTER_PROJECT})
option(ENGRAM_INSTALL "Generate the install target and the CMake package" ${ENGRAM_MASTER_PROJECT})
option(ENGRAM_WERROR "Treat warnings in project code as errors (CI)" OFF)
option(ENGRAM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(BUILD_SHARED_LIBS "Build engram as a shared library" ON)

list(APPEND CMAKE_MODULE_PATH "${PROJECT_SOURCE_DIR}/cmake")
include(GNUInstallDirs)
include(EngramCompilerOptions)

if(ENGRAM_MASTER_PROJECT AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Public dependencies (their types appear in engram's headers).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs features2d flann calib3d videoio)
# Private dependencies (hidden behind pimpl and .cpp files).
find_package(SQLite3 REQUIRED)
find_package(FLANN 1.9 REQUIRED)
find_package(ZLIB REQUIRED)
find_package(BZip2 REQUIRED)

add_subdirectory(src)

if(ENGRAM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(ENGRAM_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()

if(ENGRAM_INSTALL)
  include(EngramPackaging)
endif()
