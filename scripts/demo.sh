#!/usr/bin/env bash
# Installs the dependencies, builds Release, and runs the main job on the shared data.
# Until the mapping pipeline lands this is engram-inspect: it reads every recorded data set
# the project has (pose graphs, laser logs, trajectories, image sequences, RGB-D frames,
# loop-closure ground truth) through the io module and feeds the loop-closure images to
# Rtabmap::process(). Extra arguments are passed to engram-inspect.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

"$project_root/scripts/install-deps.sh"
cmake -S "$project_root" -B "$project_root/build" -G "$generator" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$project_root/build" --parallel "$jobs" --target engram-inspect

if [ $# -gt 0 ]; then
  exec "$project_root/build/examples/engram-inspect" "$@"
fi
if [ ! -d "$ENGRAM_DATA_DIR" ]; then
  echo "demo.sh: no shared data at $ENGRAM_DATA_DIR (set ENGRAM_DATA_DIR)" >&2
  exit 1
fi
exec "$project_root/build/examples/engram-inspect" --process "$ENGRAM_DATA_DIR"
