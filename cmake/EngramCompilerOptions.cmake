# Warning and sanitizer flags for project code only, exposed as an INTERFACE target that
# engram, its tests and its examples link privately (never propagated to consumers).
add_library(engram_project_options INTERFACE)
target_compile_options(engram_project_options INTERFACE
  $<$<CXX_COMPILER_ID:GNU,Clang,AppleClang>:-Wall -Wextra -Wpedantic>
  $<$<AND:$<BOOL:${ENGRAM_WERROR}>,$<CXX_COMPILER_ID:GNU,Clang,AppleClang>>:-Werror>)

if(ENGRAM_SANITIZE)
  target_compile_options(engram_project_options INTERFACE
    -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(engram_project_options INTERFACE -fsanitize=address,undefined)
endif()

find_program(ENGRAM_CCACHE ccache)
if(ENGRAM_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${ENGRAM_CCACHE}")
endif()
