#!/usr/bin/env bash
# README command 1: install what is missing, build in Release, run the main job on the bundled default.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
bash "$here/scripts/install-deps.sh"
bash "$here/scripts/build.sh"
bash "$here/scripts/main-job.sh" "$here/build/apps/naograsp" "${1:-$here/out}"
