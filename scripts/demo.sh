#!/usr/bin/env bash
# Installs the dependencies, builds Release, and runs the main job: appearance-based loop
# closure detection (engram-lcd) on the 84 real corridor images of the shared data, scored
# against their ground truth. Extra arguments replace the default ones of engram-lcd
# (e.g. ./scripts/demo.sh --json -q PATH_TO_IMAGES).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

"$project_root/scripts/install-deps.sh"
cmake -S "$project_root" -B "$project_root/build" -G "$generator" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$project_root/build" --parallel "$jobs" --target engram-lcd engram-inspect

if [ $# -gt 0 ]; then
  exec "$project_root/build/examples/engram-lcd" "$@"
fi
samples="$ENGRAM_DATA_DIR/lcd/rtabmap_samples"
if [ ! -d "$samples/samples" ]; then
  echo "demo.sh: no loop-closure samples at $samples (set ENGRAM_DATA_DIR to the shared data folder)" >&2
  exit 1
fi
exec "$project_root/build/examples/engram-lcd" --gt "$samples/samples_GT.bmp" "$samples/samples"
