#!/bin/sh
# End to end: engram-map maps a CARMEN log laser-only (scan odometry, proximity loop closures)
# and its trajectory reproduces the corrected log's relations better than the raw wheel
# odometry does, in translation and in rotation (the relations metric of Kuemmerle et al. 2009,
# scans matched by their readings). Also checks the export.
#   map_laser_log.sh ENGRAM_MAP ENGRAM_EVAL RAW_LOG CORRECTED_LOG OUT_DIR [ODOMETRY]
# ODOMETRY: engram-map's --odometry (fused, the default, or scans: the scans alone).
set -eu
map=$1 eval=$2 raw=$3 corrected=$4 out=$5 odometry=${6:-fused}
rm -rf "$out" && mkdir -p "$out"
"$map" -q --odometry "$odometry" --db "$out/map.db" --export "$out/export" "$raw" > "$out/map.txt"
cat "$out/map.txt"
for file in trajectory.txt laser_trajectory.txt poses.txt graph.g2o occupancy.png occupancy.pgm \
    summary.json; do
  test -s "$out/export/$file" || { echo "missing $out/export/$file"; exit 1; }
done
# At least one proximity loop closure: ", N proximity loop closures" with N >= 1.
grep -Eq ", [1-9][0-9]* proximity loop closures" "$out/map.txt"
"$eval" relations "$corrected" "$out/export/laser_trajectory.txt" --scans "$raw" --json > "$out/engram.json"
"$eval" relations "$corrected" "$raw" --scans "$raw" --json > "$out/odometry.json"
# The mean of one statistic of the JSON: mean_of FILE KEY.
mean_of() {
  sed -e "s/.*\"$2\": {[^}]*\"mean\": \([-0-9.e+]*\).*/\1/" "$1"
}
for key in translation_m rotation_rad; do
  engram=$(mean_of "$out/engram.json" $key)
  odometry=$(mean_of "$out/odometry.json" $key)
  echo "$key: engram $engram, wheel odometry $odometry"
  awk -v a="$engram" -v b="$odometry" 'BEGIN { exit !(a < b) }' || {
    echo "the map's $key error is not below the wheel odometry's"; exit 1; }
done
# The loop closures judged against the corrected log: both verdicts present, refinement only
# ever clears a loop closure the corrected poses call false, and most loop closures are right.
"$eval" loops "$out/map.db" "$corrected" --scans "$raw" --json > "$out/loops.json"
judged=$(sed -e 's/^{"loop_closures": \([0-9]*\),.*/\1/' "$out/loops.json")
false_poses=$(sed -e 's/^{"loop_closures": [0-9]*, "false": \([0-9]*\),.*/\1/' "$out/loops.json")
false_refined=$(sed -e 's/^{"loop_closures": [0-9]*, "false": [0-9]*, "false_after_refinement": \([0-9]*\),.*/\1/' "$out/loops.json")
echo "loop closures judged $judged, false $false_poses, after refinement $false_refined"
awk -v n="$judged" -v f="$false_poses" -v r="$false_refined" \
  'BEGIN { exit !(n > 0 && r <= f && 10 * f < n) }' || {
  echo "loop closures: $judged judged, $false_poses false, $false_refined after refinement"; exit 1; }
