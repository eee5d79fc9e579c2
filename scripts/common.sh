# Shared by the scripts: the project root, the parallelism, the CMake generator.
project_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
jobs="$(nproc 2>/dev/null || echo 2)"
if command -v ninja >/dev/null 2>&1; then generator=Ninja; else generator="Unix Makefiles"; fi
export ENGRAM_DATA_DIR="${ENGRAM_DATA_DIR:-$project_root/../shared/data}"

# configure_and_build <build dir> <cmake options...>
configure_and_build() {
  local build_dir="$1"
  shift
  cmake -S "$project_root" -B "$build_dir" -G "$generator" "$@"
  cmake --build "$build_dir" --parallel "$jobs"
}
