#!/usr/bin/env bash
# The physics rehearsal over simulated can scenes (issue #26's grasp-tier pass rate): the bundled clear scene's
# can (clouds/grasp_clear.yaml) at 5 x 6 positions (x 0.21-0.25 m, y -0.06 to -0.16 m) and two diameters
# (35 and 30 mm), each rendered (seed 11), run with the shipped config and `--rehearse`; prints one line per
# scene that gets a trajectory and the counts.
# Usage: scripts/rehearsal-sweep.sh [path/to/naograsp]   (default: build/apps/naograsp; needs MuJoCo)
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
app=${1:-$here/build/apps/naograsp}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
n=0 t=0 dyn=0 grasp=0
for r in 0.0175 0.015; do
  for x in 0.21 0.22 0.23 0.24 0.25; do
    for y in -0.06 -0.08 -0.10 -0.12 -0.14 -0.16; do
      sed -e "s/center_m: \[0.23, -0.12, 0.025\], radius_m: 0.0175/center_m: [$x, $y, 0.025], radius_m: $r/" \
        "$here/clouds/grasp_clear.yaml" > "$work/scene.yaml"
      "$app" simulate "$work/scene.yaml" --out "$work/scene.pcd" --seed 11 > /dev/null
      rm -rf "$work/run"
      n=$((n + 1))
      line=$("$app" grasp "$work/scene.pcd" --calib "$here/calib/calib.yaml" --out "$work/run" --rehearse 2> /dev/null |
        grep '^rehearsal' || true)
      [[ -z "$line" ]] && continue
      t=$((t + 1))
      echo "radius $r at ($x, $y): $line"
      [[ "$line" == *"dynamics pass"* ]] && dyn=$((dyn + 1))
      [[ "$line" == *"grasp (indicative) pass"* ]] && grasp=$((grasp + 1))
    done
  done
done
echo "scenes $n; trajectories $t; dynamics pass $dyn; grasp (indicative) pass $grasp"
