#!/usr/bin/env bash
# The main job: the paper's two multi-session experiments on the simulated five-session
# building (docs/experiments.md). Installs the dependencies, builds Release, generates the
# building with engram-sim (seed 1), then runs engram-experiments:
#   1. each session mapped alone, T = 700 ms;
#   2. the five sessions into one database, T = 700 ms, then without T, then with a T this
#      machine reaches (ENGRAM_DEMO_SCALED_T_MS, default auto: the 90th percentile of the
#      frame times without T) so that the memory management is at work on a map this small;
# prints the table, writes engram-report's figures for every database and summary.json, whose
# path it prints last. The robot is wheeled with a laser: loop closures are 3 DoF (--planar)
# and each neighbour link's wheel odometry is refined by the registration of the two scans
# (--icp-odometry-refinement, the reference's RGBD/NeighborLinkRefining). About 5 minutes on
# 2 cores.
#
#   ./scripts/demo.sh [OUT_DIR]       (default: build/demo)
#   ./scripts/demo.sh --lcd [ARGS]    the loop-closure detection demo on the real corridor
#                                     images instead (engram-lcd ARGS, or the shared samples)
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

"$project_root/scripts/install-deps.sh"
cmake -S "$project_root" -B "$project_root/build" -G "$generator" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$project_root/build" --parallel "$jobs" \
  --target engram-sim engram-experiments engram-lcd engram-report engram-inspect
bin="$project_root/build/examples"

if [ "${1:-}" = "--lcd" ]; then
  shift
  if [ $# -gt 0 ]; then exec "$bin/engram-lcd" "$@"; fi
  samples="$ENGRAM_DATA_DIR/lcd/rtabmap_samples"
  if [ ! -d "$samples/samples" ]; then
    echo "demo.sh: no loop-closure samples at $samples (set ENGRAM_DATA_DIR to the shared data folder)" >&2
    exit 1
  fi
  exec "$bin/engram-lcd" --gt "$samples/samples_GT.bmp" "$samples/samples"
fi

out="${1:-$project_root/build/demo}"
mkdir -p "$out"
start=$(date +%s)
if [ ! -f "$out/world/session_5/rgb.txt" ]; then
  echo "demo.sh: generating the five-session building (engram-sim --seed 1) into $out/world"
  rm -rf "$out/world"
  "$bin/engram-sim" --sessions 5 --seed 1 --out "$out/world" >/dev/null
fi
"$bin/engram-experiments" --out "$out/experiments" --planar true --icp-odometry-refinement true \
  --time-limit-ms 700 --scaled-time-limit-ms "${ENGRAM_DEMO_SCALED_T_MS:-auto}" \
  "$out"/world/session_{1,2,3,4,5}
echo "demo.sh: done in $(($(date +%s) - start)) s"
echo "$out/experiments/summary.json"
