#!/usr/bin/env bash
# Configures and builds naograsp in Release into build/ (or $NAOGRASP_BUILD_DIR). Extra arguments go to cmake.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=${NAOGRASP_BUILD_DIR:-$here/build}
gen=()
command -v ninja >/dev/null && gen=(-G Ninja)
if [[ ! -f "$build/CMakeCache.txt" ]]; then
  cmake -S "$here" -B "$build" "${gen[@]}" -DCMAKE_BUILD_TYPE=Release "$@"
elif (($#)); then
  cmake -S "$here" -B "$build" "$@"
fi
cmake --build "$build" --parallel "$(nproc)"
