#!/usr/bin/env bash
# The library as its users get it (ctest test `package_consumer`): installs the already-built tree BUILD_DIR
# into a temporary prefix, checks what was installed, and builds and runs the consumer program
# tests/package/consumer.cpp (FK, and the perception pipeline on clouds/clear.pcd after a trip through a PCL
# cloud) three ways:
#   1. find_package(naograsp CONFIG COMPONENTS kinematics perception) against the installed prefix, and
#      without components for tests/package/consumer_all.cpp (every module: a calibration, a grasp run),
#      and a shared library linking the kinematics module (tests/package/plugin.cpp: position-independent code);
#   2. pkg-config (naograsp-kinematics, naograsp-perception) against the installed prefix;
#   3. add_subdirectory() of this source tree (builds only the modules the program links).
# Usage: scripts/check-package.sh BUILD_DIR [CXX_COMPILER]. Prints one line per step; exits 1 on the first
# failure. NAOGRASP_PACKAGE_KEEP=1 keeps the temporary folder.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=$(cd "${1:?usage: check-package.sh BUILD_DIR [CXX_COMPILER]}" && pwd)
cxx=${2:-${CXX:-c++}}
work=$(mktemp -d "${TMPDIR:-/tmp}/naograsp-package.XXXXXX")
if [[ "${NAOGRASP_PACKAGE_KEEP:-0}" != "1" ]]; then trap 'rm -rf "$work"' EXIT; fi
gen=()
command -v ninja >/dev/null && gen=(-G Ninja)
jobs=$(nproc)
capture=$here/clouds/clear.pcd
truth=$here/clouds/clear.truth.json
fail() { echo "check-package: $*" >&2; exit 1; }
log() { echo "check-package: $*"; }
# Runs a step quietly; on failure shows its output.
quiet() {
  local out=$work/step.log
  if ! "$@" >"$out" 2>&1; then cat "$out" >&2; fail "failed: $*"; fi
}

prefix=$work/prefix
quiet cmake --install "$build" --prefix "$prefix"
log "installed into a temporary prefix"

# What a user gets: every module's static library and headers, the CMake package, the pkg-config files;
# not the peers (benchmark baselines), and no installed header includes one that is not installed.
libdir=$(cd "$prefix" && dirname "$(find . -name libnaograsp_core.a | head -1)")
[[ -n $libdir && $libdir != . ]] || fail "libnaograsp_core.a not installed"
for m in core kinematics calibration perception planning mapping grasp workflow; do
  [[ -f $prefix/$libdir/libnaograsp_$m.a ]] || fail "libnaograsp_$m.a not installed"
  [[ -d $prefix/include/naograsp/$m ]] || fail "include/naograsp/$m not installed"
  [[ -f $prefix/$libdir/pkgconfig/naograsp-$m.pc ]] || fail "naograsp-$m.pc not installed"
done
[[ -f $prefix/$libdir/cmake/naograsp/naograspConfig.cmake ]] || fail "naograspConfig.cmake not installed"
[[ -f $prefix/$libdir/pkgconfig/naograsp.pc ]] || fail "naograsp.pc not installed"
[[ ! -e $prefix/include/naograsp/peers && ! -e $prefix/$libdir/libnaograsp_peers.a ]] || fail "the peers were installed"
while IFS= read -r inc; do
  [[ -f $prefix/include/$inc ]] || fail "an installed header includes $inc, which is not installed"
done < <(grep -rhoE '#include[[:space:]]*"naograsp/[^"]+"' "$prefix/include" | sed -E 's/.*"(.*)"/\1/' | sort -u)
log "installed: 8 module libraries, their headers, naograspConfig.cmake, 9 pkg-config files"

run_consumer() {
  local exe=$1 how=$2 out
  out=$("$exe" "$capture" "$truth" 2>&1) || { echo "$out" >&2; fail "$how: the consumer program failed"; }
  log "$how: $(tr '\n' ';' <<<"$out")"
}

# 1. find_package against the installed prefix.
quiet cmake -S "$here/tests/package" -B "$work/find_package" "${gen[@]}" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_PREFIX_PATH="$prefix" -DNAOGRASP_CONSUMER_MODE=find_package
quiet cmake --build "$work/find_package" --parallel "$jobs"
run_consumer "$work/find_package/naograsp_consumer" "find_package"
out=$("$work/find_package/naograsp_consumer_all" "$here/calib/pairs_canonical.csv" "$here/clouds/grasp_clear.pcd" \
      "$here/calib/calib.yaml" "$here/grasp/grasp.yaml" 2>&1) || { echo "$out" >&2; fail "find_package: every module: the program failed"; }
log "find_package, every module: $(tr '\n' ';' <<<"$out")"
out=$("$work/find_package/naograsp_plugin_host" 2>&1) || { echo "$out" >&2; fail "find_package: the shared-library program failed"; }
log "find_package, $out"

# 2. pkg-config against the installed prefix.
pc_flags=$(PKG_CONFIG_PATH="$prefix/$libdir/pkgconfig" pkg-config --cflags --libs naograsp-kinematics naograsp-perception) ||
  fail "pkg-config cannot resolve naograsp-kinematics naograsp-perception"
# shellcheck disable=SC2086  # the flags are words
quiet "$cxx" -std=c++17 -O1 "$here/tests/package/consumer.cpp" -o "$work/pkg_config_consumer" $pc_flags
run_consumer "$work/pkg_config_consumer" "pkg-config"

# 3. add_subdirectory() of the source tree (no install): only the linked modules are built.
quiet cmake -S "$here/tests/package" -B "$work/subdirectory" "${gen[@]}" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_CXX_COMPILER="$cxx" -DNAOGRASP_CONSUMER_MODE=subdirectory -DNAOGRASP_SOURCE="$here"
quiet cmake --build "$work/subdirectory" --parallel "$jobs" --target naograsp_consumer
run_consumer "$work/subdirectory/naograsp_consumer" "add_subdirectory"
log "ok"
