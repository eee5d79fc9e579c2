#!/usr/bin/env bash
# Installs the dependencies, builds, and runs the whole test suite.
#
#   ./scripts/test.sh               Release build in build/, all tests (unit, end-to-end, package)
#   ./scripts/test.sh --sanitizers  also a Debug build with AddressSanitizer and
#                                   UndefinedBehaviorSanitizer in build-sanitize/ (clang when
#                                   installed, else the default compiler), unit tests
#   ./scripts/test.sh --werror      warnings in project code are errors (set when CI=true)
#
# The shared real data is read from $ENGRAM_DATA_DIR (default ../shared/data); tests that need
# it skip with a message when it is missing.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

sanitizers=false
werror=OFF
[ "${CI:-}" = "true" ] && werror=ON
for argument in "$@"; do
  case "$argument" in
    --sanitizers) sanitizers=true ;;
    --werror) werror=ON ;;
    -h|--help) sed -n '2,11p' "$0"; exit 0 ;;
    *) echo "test.sh: unknown option '$argument' (see --help)" >&2; exit 2 ;;
  esac
done

"$project_root/scripts/install-deps.sh"

start=$(date +%s)
configure_and_build "$project_root/build" -DCMAKE_BUILD_TYPE=Release -DENGRAM_WERROR="$werror"
ctest --test-dir "$project_root/build" --output-on-failure --parallel "$jobs"

if $sanitizers; then
  # clang when there is one: it compiles this code base under ASan and UBSan about 40 % faster
  # than g++ (measured on src/graph/gauss_newton.cpp), which is most of the sanitizer pass.
  sanitizer_compiler="$(command -v clang++-14 || command -v clang++ || command -v c++)"
  configure_and_build "$project_root/build-sanitize" -DCMAKE_BUILD_TYPE=Debug \
    -DCMAKE_CXX_COMPILER="$sanitizer_compiler" \
    -DENGRAM_SANITIZE=ON -DENGRAM_WERROR="$werror" -DENGRAM_BUILD_EXAMPLES=OFF
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    ctest --test-dir "$project_root/build-sanitize" --output-on-failure --parallel "$jobs" -L unit
fi
echo "test.sh: finished in $(( $(date +%s) - start )) s"
