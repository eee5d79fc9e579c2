# Downstream-consumer tests: the same small project (tests/find_package) built
#  (1) with find_package(Engram) against the package installed into a temporary prefix,
#  (2) with find_package(Engram) against the build tree (Engram_DIR = build dir),
#  (3) with add_subdirectory(<engram source>) (tests/add_subdirectory).
set(ENGRAM_PACKAGE_TEST_DIR "${PROJECT_BINARY_DIR}/package_tests")
set(ENGRAM_PACKAGE_PREFIX "${ENGRAM_PACKAGE_TEST_DIR}/prefix")
set(ENGRAM_FORWARDED_OPTIONS
  -DCMAKE_BUILD_TYPE=${CMAKE_BUILD_TYPE}
  -DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER})
if(CMAKE_CXX_COMPILER_LAUNCHER)
  list(APPEND ENGRAM_FORWARDED_OPTIONS -DCMAKE_CXX_COMPILER_LAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER})
endif()

add_test(NAME package_install
  COMMAND ${CMAKE_COMMAND} --install ${PROJECT_BINARY_DIR} --prefix ${ENGRAM_PACKAGE_PREFIX})
set_tests_properties(package_install PROPERTIES FIXTURES_SETUP engram_installed LABELS package)

add_test(NAME find_package_consumer
  COMMAND ${CMAKE_CTEST_COMMAND}
    --build-and-test "${CMAKE_CURRENT_SOURCE_DIR}/find_package" "${ENGRAM_PACKAGE_TEST_DIR}/installed"
    --build-generator ${CMAKE_GENERATOR}
    --build-options ${ENGRAM_FORWARDED_OPTIONS} -DCMAKE_PREFIX_PATH=${ENGRAM_PACKAGE_PREFIX}
      -DENGRAM_EXPECTED_DIR=${ENGRAM_PACKAGE_PREFIX}
    --test-command engram_consumer)
set_tests_properties(find_package_consumer PROPERTIES FIXTURES_REQUIRED engram_installed LABELS package)

add_test(NAME find_package_build_tree_consumer
  COMMAND ${CMAKE_CTEST_COMMAND}
    --build-and-test "${CMAKE_CURRENT_SOURCE_DIR}/find_package" "${ENGRAM_PACKAGE_TEST_DIR}/build_tree"
    --build-generator ${CMAKE_GENERATOR}
    --build-options ${ENGRAM_FORWARDED_OPTIONS} -DEngram_DIR=${PROJECT_BINARY_DIR}
      -DENGRAM_EXPECTED_DIR=${PROJECT_BINARY_DIR}
    --test-command engram_consumer)
set_tests_properties(find_package_build_tree_consumer PROPERTIES LABELS package)

# engram as a subproject: configured, not compiled (compiling the library a second time took
# CI about ten minutes of its two cores); tests/add_subdirectory/CMakeLists.txt checks the
# targets, their aliases and every source and include path at configure time.
add_test(NAME add_subdirectory_consumer
  COMMAND ${CMAKE_COMMAND} -S "${CMAKE_CURRENT_SOURCE_DIR}/add_subdirectory"
    -B "${ENGRAM_PACKAGE_TEST_DIR}/add_subdirectory" -G ${CMAKE_GENERATOR}
    ${ENGRAM_FORWARDED_OPTIONS} -DENGRAM_SOURCE_DIR=${PROJECT_SOURCE_DIR})
set_tests_properties(add_subdirectory_consumer PROPERTIES LABELS package)

# The examples folder is a standalone project too: configured against the installed package,
# and one tool (with the tools' common layer) built and run; the main build has compiled every
# tool already, against the build tree.
add_test(NAME examples_against_installed_package
  COMMAND ${CMAKE_CTEST_COMMAND}
    --build-and-test "${PROJECT_SOURCE_DIR}/examples" "${ENGRAM_PACKAGE_TEST_DIR}/examples"
    --build-generator ${CMAKE_GENERATOR}
    --build-options ${ENGRAM_FORWARDED_OPTIONS} -DCMAKE_PREFIX_PATH=${ENGRAM_PACKAGE_PREFIX}
    --build-target engram-inspect
    --test-command engram-inspect "${PROJECT_SOURCE_DIR}/cmake")
set_tests_properties(examples_against_installed_package PROPERTIES
  FIXTURES_REQUIRED engram_installed LABELS package)
