#!/usr/bin/env bash
# Installs Engram's build dependencies from Debian/Ubuntu packages. A no-op when everything is
# already installed; uses sudo when not run as root.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config ccache
  libeigen3-dev
  libopencv-dev
  libflann-dev liblz4-dev
  libsqlite3-dev
  libgtest-dev
  zlib1g-dev libbz2-dev
  libcli11-dev nlohmann-json3-dev  # the example tools' flags and JSON output
)
# Optional: the benchmarks' library, and clang with its sanitizer runtime for the faster
# sanitizer pass of test.sh (it falls back on the default compiler without them).
optional_packages=(libbenchmark-dev clang libclang-rt-dev)

is_installed() {
  dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q "install ok installed"
}

missing=()
for package in "${packages[@]}" "${optional_packages[@]}"; do
  is_installed "$package" || missing+=("$package")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all dependencies are installed"
  exit 0
fi

if ! command -v apt-get >/dev/null 2>&1; then
  echo "install-deps: apt-get not found; install these packages by hand: ${missing[*]}" >&2
  exit 1
fi

sudo_command=()
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then
    sudo_command=(sudo)
  else
    echo "install-deps: not root and no sudo; install these packages: ${missing[*]}" >&2
    exit 1
  fi
fi

echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
"${sudo_command[@]}" apt-get update -qq
# --no-install-recommends keeps libopencv-dev from pulling in Java, docs and data packages.
"${sudo_command[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
