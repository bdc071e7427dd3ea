#!/usr/bin/env bash
# The kinematics demo (run by the main job after the grasp runs).
#   kinematics-demo.sh <path-to-naograsp> <outdir>
# FK of the paper's eight Table 2.2 samples, position-only IK back from the FK hand point, FK of the IK answer
# (round-trip error), printed as a table; then the right hand's workspace exported into <outdir>.
set -euo pipefail
if [[ $# -ne 2 ]]; then
  echo "usage: kinematics-demo.sh <path-to-naograsp> <outdir>" >&2
  exit 2
fi
app=$1
out=$2
if [[ ! -x "$app" ]]; then
  echo "kinematics-demo.sh: $app is not an executable naograsp" >&2
  exit 2
fi
mkdir -p "$out"

# Table 2.2 of the paper: joints (deg) and the hand point it reports (mm).
samples=(
  "20.34 -60 -64.25 0.00|79.49 -300.44 64.83"
  "45.89 -18.43 -0.61 13.24|135.78 -155.84 -58.15"
  "-2.39 -1.85 -100.52 2.09|217.50 -132.90 107.25"
  "-56.71 10.00 102.00 41.25|41.30 -83.19 301.15"
  "3.48 3.94 9.34 9.24|215.41 -78.07 77.70"
  "100.52 -15.74 -45.78 17.23|-69.69 -156.26 -96.07"
  "-95.27 -20.99 33.26 40.54|-48.29 -116.57 294.27"
  "3.06 5.46 -59.04 57.87|157.46 -58.39 2.55"
)

fk_mm() {  # joints (deg) -> "x y z" (mm); --no-limits because sample 1 lies outside the limits
  "$app" fk --arm right --no-limits --deg "$@" | awk '/^hand position/ {print $(NF-2), $(NF-1), $NF}'
}

echo "Table 2.2 round trip (right arm, 4-DOF): FK -> position IK (seeded with the sample) -> FK"
printf '%-2s | %-32s | %-26s | %-26s | %-36s | %s\n' "#" "joints (deg)" "FK hand (mm)" "paper (mm)" \
  "IK joints (deg)" "FK(IK) error (mm)"
i=0
for s in "${samples[@]}"; do
  i=$((i + 1))
  q=${s%%|*}
  paper=${s##*|}
  # shellcheck disable=SC2086
  p=$(fk_mm $q)
  seed=$(echo $q | awk '{ r = $4 < 2 ? 2 : $4; print $1, $2, $3, r }')  # seed within the limits
  # shellcheck disable=SC2086
  ik=$("$app" ik --arm right --mm $p --seed-deg $seed 2>&1 | awk '/^solution 1:/ {print $4, $6, $8, $10}') || true
  if [[ -z "$ik" ]]; then
    printf '%-2s | %-32s | %-26s | %-26s | %-36s | %s\n' "$i" "$q" "$p" "$paper" "no in-limits solution" "-"
    continue
  fi
  # shellcheck disable=SC2086
  p2=$(fk_mm $ik)
  err=$(awk -v a="$p" -v b="$p2" 'BEGIN { split(a, x, " "); split(b, y, " ");
        printf "%.2e", sqrt((x[1]-y[1])^2 + (x[2]-y[2])^2 + (x[3]-y[3])^2) }')
  printf '%-2s | %-32s | %-26s | %-26s | %-36s | %s\n' "$i" "$q" "$p" "$paper" "$ik" "$err"
done
echo "(printed FK values have 0.01 mm resolution, so the round-trip error shows the print rounding)"
echo "sample 1: elbow roll 0 deg is below the 2 deg limit (stretched, singular arm); IK answers with the elbow"
echo "roll at its limit and another elbow yaw, which reaches the same hand point."
echo

"$app" workspace --arm right --method joint --step-deg 5 --out "$out/workspace_right_joint.pcd"
"$app" workspace --arm right --method geometric --spacing-mm 10 --out "$out/workspace_right_geometric.ply"
echo
echo "outputs:"
echo "  $out/workspace_right_joint.pcd      (hand points over the joint grid, torso frame, m)"
echo "  $out/workspace_right_geometric.ply  (10 mm grid points reachable by the analytical IK)"
