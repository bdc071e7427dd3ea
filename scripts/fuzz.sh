#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, ASan+UBSan) and runs each for a bounded time on a copy of its seed
# corpus. Any crash, leak or sanitizer report fails the run; the reproducer is kept in build-fuzz/findings/.
# Usage: scripts/fuzz.sh [seconds-per-target (default 30)] [target ...]
# A longer local run: scripts/fuzz.sh 3600 pcd_fuzz    (then add crashes as regression tests)
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
secs=${1:-30}
shift || true
build=${NAOGRASP_FUZZ_DIR:-$here/build-fuzz}
if [[ ! -f "$build/CMakeCache.txt" ]]; then
  CC=clang CXX=clang++ cmake -S "$here" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DNAOGRASP_BUILD_FUZZ=ON -DNAOGRASP_BUILD_TESTS=OFF -DNAOGRASP_BUILD_BENCH=OFF -DNAOGRASP_BUILD_APPS=OFF \
    -DNAOGRASP_WITH_PEERS=OFF
fi
targets=("$@")
if ((${#targets[@]} == 0)); then
  for f in "$here"/tests/fuzz/*_fuzz.cpp; do targets+=("$(basename "$f" .cpp)"); done
fi
cmake --build "$build" --parallel "$(nproc)" --target "${targets[@]}"
mkdir -p "$build/findings"
status=0
for t in "${targets[@]}"; do
  name=${t%_fuzz}
  work=$(mktemp -d)
  [[ -d "$here/tests/fuzz/corpus/$name" ]] && cp -r "$here/tests/fuzz/corpus/$name/." "$work/"
  echo "== fuzz $t for ${secs}s =="
  if ! ASAN_OPTIONS=detect_leaks=1 "$build/tests/fuzz/$t" -max_total_time="$secs" -max_len=65536 -rss_limit_mb=2048 \
       -artifact_prefix="$build/findings/$name-" -print_final_stats=1 "$work" 2> "$build/findings/$name.log"; then
    echo "FUZZ FAILURE in $t (see $build/findings/$name.log):"
    tail -n 30 "$build/findings/$name.log"
    status=1
  else
    grep -E 'stat::number_of_executed_units|Done [0-9]+ runs' "$build/findings/$name.log" | tail -n 2
  fi
  rm -rf "$work"
done
exit $status
