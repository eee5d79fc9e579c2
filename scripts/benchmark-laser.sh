#!/usr/bin/env bash
# Laser-only mapping of every log in $ENGRAM_DATA_DIR/laser (a benchmark: never run in CI).
#
#   ./scripts/benchmark-laser.sh OUT_DIR [LOG_NAME...]
#
# Each raw log is mapped with the wheels (engram-map --odometry fused) and from its scans alone
# (--odometry scans), and cut into 3 sessions at a third and two thirds of its duration
# (--split-at, with the wheels); each corrected log from its scans alone (their ODOM lines are
# corrected poses, not odometry). Per run: consecutive and long-range relations against the corrected log
# (engram-eval relations, with and without --long-range), loop closures, wall time against the
# log's duration; OUT_DIR/<run>/ holds the export (occupancy.png, ...) and OUT_DIR/table.md the
# table (a corrected log's run is named <log>-corrected). LOG_NAME restricts the runs to those names
# (e.g. intel csail).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

[ $# -ge 1 ] || { sed -n '2,13p' "$0"; exit 2; }
out="$1"
shift
data="${ENGRAM_DATA_DIR:-$project_root/../shared/data}/laser"
# ENGRAM_BIN_DIR: the tools to run (default build/examples).
bin="${ENGRAM_BIN_DIR:-$project_root/build/examples}"
[ -x "$bin/engram-map" ] || { echo "benchmark-laser.sh: build first ($bin/engram-map)" >&2; exit 2; }
[ -d "$data" ] || { echo "benchmark-laser.sh: no laser data in $data" >&2; exit 2; }
mkdir -p "$out"

selected=("$@")
is_selected() {
  [ ${#selected[@]} -eq 0 ] && return 0
  for name in "${selected[@]}"; do [ "$name" = "$1" ] && return 0; done
  return 1
}

decompress() {
  case "$1" in
    *.bz2) bzcat "$1" ;;
    *.gz) zcat "$1" ;;
    *) cat "$1" ;;
  esac
}

# Seconds between the first and the last front laser line (the logger clock, the last field).
duration() {
  decompress "$1" | awk '$1 == "FLASER" || $1 == "ROBOTLASER1" {
      if (!seen) { first = $NF; seen = 1 } last = $NF }
    END { printf "%.0f", last - first }'
}

# relations REF EST SCANS [--long-range]: "mean ± std m, mean ± std°" or the refusal.
relations() {
  local json
  if json=$("$bin/engram-eval" relations "$1" "$2" --scans "$3" ${4:-} --json 2>/dev/null); then
    python3 -c 'import json,sys,math
j=json.loads(sys.argv[1]); t=j["translation_m"]; r=j["rotation_rad"]; d=180/math.pi
print("%.4f ± %.4f m, %.2f ± %.2f° (%d)" % (t["mean"], t["std"], r["mean"]*d, r["std"]*d, j["evaluated"]))' "$json"
  else
    echo "refused"
  fi
}

# run NAME LOG CORRECTED MODE [SPLIT]: SPLIT the --split-at of engram-map.
run() {
  local name="$1" log="$2" corrected="$3" mode="$4" split="${5:-}"
  local folder="$out/$1-$4${5:+-split}"
  rm -rf "$folder" && mkdir -p "$folder"
  local start end summary
  start=$(date +%s.%N)
  if ! summary=$("$bin/engram-map" -q --odometry "$mode" --db "$folder/map.db" \
      --export "$folder/export" ${split:+--split-at "$split"} "$log" 2>"$folder/stderr.txt"); then
    echo "| $name | $mode${split:+ split at $split} | failed: $(tail -1 "$folder/stderr.txt") | | | |" \
      | tee -a "$out/table.md"
    return 0
  fi
  end=$(date +%s.%N)
  summary=$(echo "$summary" | head -1)
  local wall seconds
  wall=$(python3 -c "print('%.1f' % ($end - $start))")
  seconds=$(duration "$log")
  local judged=""
  local consecutive="—" long_range="—"
  if [ -n "$corrected" ]; then
    consecutive=$(relations "$corrected" "$folder/export/laser_trajectory.txt" "$log")
    long_range=$(relations "$corrected" "$folder/export/laser_trajectory.txt" "$log" --long-range)
    # False loop closures: off by more than 0.3 m or 3 degrees from the corrected poses.
    judged=$("$bin/engram-eval" loops "$folder/map.db" "$corrected" --scans "$log" --json 2>/dev/null \
      | python3 -c 'import json,sys; j=json.load(sys.stdin)
print("; %d false of %d judged (%d after refinement)" % (j["false"], j["loop_closures"], j["false_after_refinement"]))' 2>/dev/null || echo "; loops not judged")
  fi
  local loops proximity scan_loops sessions
  proximity=$(echo "$summary" | sed -n 's/.* \([0-9]*\) proximity loop closures.*/\1/p')
  scan_loops=$(echo "$summary" | sed -n 's/.* \([0-9]*\) scan loop closures.*/\1/p')
  loops="${proximity:-0} + ${scan_loops:-0}${judged}"
  if [ -n "$split" ]; then
    sessions=$(python3 -c 'import json,sys; j=json.load(open(sys.argv[1]))
print("%s of %s sessions joined" % (j.get("connected_sessions", "?"), j.get("sessions", "?")))' \
      "$folder/export/summary.json" 2>/dev/null || echo "?")
    loops="$loops; $sessions"
  fi
  # The corrected logs of some buildings stamp every line alike: no duration then.
  local speed
  # ... or jump by years (infinite-corridor): no duration either.
  speed=$(python3 -c "s = $seconds; print('of %s s (%.0f×)' % (s, s / $wall) if 0 < s < 1e6 else '(the log has no usable clock)')")
  echo "| $name | $mode${split:+ split at $split} | $consecutive | $long_range | $loops | $wall s $speed |" \
    | tee -a "$out/table.md"
  echo "$summary" > "$folder/summary.txt"
}

echo "| log | odometry | consecutive relations | long-range relations | loop closures (proximity + scan) | wall time (× real time) |" > "$out/table.md"
echo "|---|---|---|---|---|---|" >> "$out/table.md"
# Raw logs and their corrected logs (fr-clinic has none).
for pair in "intel:intel" "fr079:freiburg-079" "mit-csail:csail" "fr-clinic_robotlaser:"; do
  raw="${pair%%:*}" corrected_name="${pair##*:}"
  is_selected "$raw" || continue
  corrected=""
  [ -n "$corrected_name" ] && corrected="$data/corrected/$corrected_name-corrected.log.gz"
  for mode in fused scans; do run "$raw" "$data/$raw.clf.bz2" "$corrected" "$mode"; done
  seconds=$(duration "$data/$raw.clf.bz2")
  run "$raw" "$data/$raw.clf.bz2" "$corrected" fused "$((seconds / 3)),$((2 * seconds / 3))"
done
for corrected in "$data"/corrected/*-corrected.log.gz; do
  name="$(basename "$corrected" -corrected.log.gz)"
  is_selected "$name" || continue
  run "$name-corrected" "$corrected" "$corrected" scans
done
echo "$out/table.md"
