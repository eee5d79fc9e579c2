# FindFLANN: Debian's libflann-dev ships only a pkg-config file, so this module provides the
# imported target FLANN::FLANN (the C++ library, header-mostly, with LZ4 for serialization).
#
# Result variables: FLANN_FOUND, FLANN_INCLUDE_DIR, FLANN_LIBRARY, FLANN_VERSION.
find_package(PkgConfig QUIET)
if(PKG_CONFIG_FOUND)
  pkg_check_modules(PC_FLANN QUIET flann)
endif()

find_path(FLANN_INCLUDE_DIR flann/flann.hpp HINTS ${PC_FLANN_INCLUDE_DIRS})
find_library(FLANN_LIBRARY NAMES flann_cpp HINTS ${PC_FLANN_LIBRARY_DIRS})
find_library(FLANN_LZ4_LIBRARY NAMES lz4 HINTS ${PC_FLANN_LIBRARY_DIRS})

if(FLANN_INCLUDE_DIR AND EXISTS "${FLANN_INCLUDE_DIR}/flann/config.h")
  file(STRINGS "${FLANN_INCLUDE_DIR}/flann/config.h" _flann_version_line
       REGEX "#define FLANN_VERSION_ \"[0-9.]+\"")
  string(REGEX REPLACE ".*\"([0-9.]+)\".*" "\\1" FLANN_VERSION "${_flann_version_line}")
endif()

include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(FLANN
  REQUIRED_VARS FLANN_LIBRARY FLANN_INCLUDE_DIR FLANN_LZ4_LIBRARY
  VERSION_VAR FLANN_VERSION)

if(FLANN_FOUND AND NOT TARGET FLANN::FLANN)
  add_library(FLANN::FLANN UNKNOWN IMPORTED)
  set_target_properties(FLANN::FLANN PROPERTIES
    IMPORTED_LOCATION "${FLANN_LIBRARY}"
    INTERFACE_INCLUDE_DIRECTORIES "${FLANN_INCLUDE_DIR}"
    INTERFACE_LINK_LIBRARIES "${FLANN_LZ4_LIBRARY}")
endif()
mark_as_advanced(FLANN_INCLUDE_DIR FLANN_LIBRARY FLANN_LZ4_LIBRARY)
