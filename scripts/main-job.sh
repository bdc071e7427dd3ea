#!/usr/bin/env bash
# The main job: an obstacle-aware grasp run on the bundled simulated capture (clouds/grasp_obstacle.pcd: a
# block stands across the straight hand path) with the bundled calibration (calib/calib.yaml, made by
# `naograsp calibrate`), then the same on the scene without the obstacle for comparison (expected: a
# planned detour with the block, straight segments without), then the kinematics demo.
#   main-job.sh <path-to-naograsp> <outdir>
set -euo pipefail
if [[ $# -ne 2 ]]; then
  echo "usage: main-job.sh <path-to-naograsp> <outdir>" >&2
  exit 2
fi
app=$1
out=$2
here=$(cd "$(dirname "$0")/.." && pwd)
if [[ ! -x "$app" ]]; then
  echo "main-job.sh: $app is not an executable naograsp" >&2
  exit 2
fi
mkdir -p "$out"
for scene in grasp_obstacle grasp_clear; do
  echo "== naograsp grasp clouds/$scene.pcd =="
  "$app" grasp "$here/clouds/$scene.pcd" --calib "$here/calib/calib.yaml" --config "$here/grasp/grasp.yaml" \
    --out "$out/$scene"
  echo
done
echo "== kinematics demo =="
bash "$here/scripts/kinematics-demo.sh" "$app" "$out/kinematics"
echo
echo "Outputs: $out/grasp_obstacle/ (the main run: trajectory.json for ALMotion.angleInterpolation,"
echo "         trajectory.csv, report.json, scene.png, scene.ply), $out/grasp_clear/, $out/kinematics/"
