#!/usr/bin/env bash
# The layering rules of DEVELOPERS.md, checked over the #include lines (run by ctest as `layering`):
#  1. a module's headers and sources (include/naograsp/<m>/, src/<m>/) include only naograsp/<d>/ headers of
#     the modules <m> may depend on (the table below);
#  2. no library file includes the app layer (apps/app_*.hpp), and tests and benchmarks do not either;
#  3. public headers include no PCL, OpenCV, OctoMap, FCL or Ceres header, except the named adapter
#     include/naograsp/perception/pcl_convert.hpp.
# Prints one line per violation (file:line: rule) and exits 1 when there is any.
set -euo pipefail
root=$(cd "${1:-$(dirname "$0")/..}" && pwd)
declare -A allowed=(
  [core]=""
  [kinematics]="core"
  [calibration]="core"
  [perception]="core"
  [planning]="core"
  [mapping]="core kinematics"
  [grasp]="core kinematics calibration perception planning mapping"
  [workflow]="core kinematics calibration perception planning mapping grasp"
  [peers]="core kinematics perception planning"
  [physics]="core kinematics perception mapping grasp"
)
bad=0
report() { echo "$1"; bad=1; }
for m in "${!allowed[@]}"; do
  ok=" $m ${allowed[$m]} "
  for dir in "$root/include/naograsp/$m" "$root/src/$m"; do
    [[ -d $dir ]] || continue
    while IFS= read -r hit; do
      file=${hit%%:*}; rest=${hit#*:}; line=${rest%%:*}
      dep=$(sed -E 's|.*#include[[:space:]]*"naograsp/([a-z_]+)/.*|\1|' <<<"$rest")
      [[ $ok == *" $dep "* ]] || report "${file#$root/}:$line: module '$m' includes naograsp/$dep/ (allowed: ${allowed[$m]:-none})"
    done < <(grep -rnE '^[[:space:]]*#include[[:space:]]*"naograsp/[a-z_]+/' "$dir" || true)
  done
done
for dir in include src tests bench; do
  while IFS= read -r hit; do
    report "${hit%%:*}:$(cut -d: -f2 <<<"$hit"): includes the app layer (apps/app_*.hpp): move what it needs into a library"
  done < <(cd "$root" && grep -rnE '^[[:space:]]*#include[[:space:]]*"app_[a-z_]+\.hpp"' "$dir" || true)
done
while IFS= read -r hit; do
  file=${hit%%:*}
  [[ $file == include/naograsp/perception/pcl_convert.hpp ]] && continue
  report "$file:$(cut -d: -f2 <<<"$hit"): public header includes a third-party implementation header (keep it in a .cpp)"
done < <(cd "$root" && grep -rnE '^[[:space:]]*#include[[:space:]]*<(pcl|opencv2|octomap|fcl|ceres|ompl|kdl|mujoco)/' include || true)
if ((bad)); then
  echo "check-layering: violations found (rules in DEVELOPERS.md, 'Layering')"
  exit 1
fi
echo "check-layering: every include follows the layering rules"
