#!/usr/bin/env bash
# Regenerates the shipped captures and truth files from the scene YAMLs, deterministically (fixed seeds).
# Usage: clouds/regenerate.sh [path/to/naograsp]   (default: build/apps/naograsp)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
app=${1:-$here/../build/apps/naograsp}
seed=1
for scene in clear obstacle cluttered; do
  "$app" simulate "$here/$scene.yaml" --out "$here/$scene.pcd" --truth "$here/$scene.truth.json" --seed "$seed" --compressed
  seed=$((seed + 1))
done
# The grasp run's scenes (with and without the obstacle), seeds 11 and 12.
"$app" simulate "$here/grasp_clear.yaml" --out "$here/grasp_clear.pcd" --truth "$here/grasp_clear.truth.json" --seed 11 --compressed
"$app" simulate "$here/grasp_obstacle.yaml" --out "$here/grasp_obstacle.pcd" --truth "$here/grasp_obstacle.truth.json" --seed 12 --compressed
