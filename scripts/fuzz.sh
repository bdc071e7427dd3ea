#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, ASan+UBSan) and runs each for a bounded time on a copy of its seed
# corpus. Any crash, leak or sanitizer report fails the run; the reproducer is kept in build-fuzz/findings/.
# Usage: scripts/fuzz.sh [seconds-per-target (default 30)] [target ...]
# Each target runs in one process on build-fuzz/corpus/<name>/, seeded from tests/fuzz/corpus/<name>/
# and kept between runs, so a longer run continues where the last one stopped. One line per target gives the
# executions and seconds. NAOGRASP_JOBS sets the build parallelism (default: nproc).
# A longer local run, one target at a time: scripts/fuzz.sh 600 pcd_fuzz   (crashes: add the input to
# tests/fuzz/regressions/<name>_<what>.<ext>, fix, and fuzz_regression_test replays it)
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
secs=${1:-30}
shift || true
build=${NAOGRASP_FUZZ_DIR:-$here/build-fuzz}
if [[ ! -f "$build/CMakeCache.txt" ]]; then
  CC=clang CXX=clang++ cmake -S "$here" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O2 -gline-tables-only -DNDEBUG" -DNAOGRASP_BUILD_FUZZ=ON -DNAOGRASP_BUILD_TESTS=OFF -DNAOGRASP_BUILD_BENCH=OFF -DNAOGRASP_BUILD_APPS=OFF \
    -DNAOGRASP_WITH_PEERS=OFF
fi
targets=("$@")
if ((${#targets[@]} == 0)); then
  for f in "$here"/tests/fuzz/*_fuzz.cpp; do targets+=("$(basename "$f" .cpp)"); done
fi
start=$(date +%s)
cmake --build "$build" --parallel "${NAOGRASP_JOBS:-$(nproc)}" --target "${targets[@]}"
echo "fuzz: built ${#targets[@]} targets in $(( $(date +%s) - start )) s"
mkdir -p "$build/findings"
status=0
for t in "${targets[@]}"; do
  name=${t%_fuzz}
  work="$build/corpus/$name"
  mkdir -p "$work"
  [[ -d "$here/tests/fuzz/corpus/$name" ]] && cp -r "$here/tests/fuzz/corpus/$name/." "$work/"
  t0=$(date +%s)
  # -timeout: one input taking longer than 25 s is a finding (a hang). UBSan halts too: the fuzz build
  # compiles with recoverable UBSan, which would otherwise only print.
  if ! ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
       "$build/tests/fuzz/$t" -max_total_time="$secs" -max_len=65536 -rss_limit_mb=2048 -timeout=25 \
       -artifact_prefix="$build/findings/$name-" -print_final_stats=1 "$work" \
       2> "$build/findings/$name.log"; then
    echo "FUZZ FAILURE in $t (see $build/findings/$name.log):"
    tail -n 30 "$build/findings/$name.log"
    status=1
  else
    execs=$(grep -E 'stat::number_of_executed_units' "$build/findings/$name.log" | tail -n 1 | awk '{print $2}')
    echo "fuzz $t: ${execs:-?} executions in $(( $(date +%s) - t0 )) s, corpus $(ls "$work" | wc -l) inputs"
  fi
done
exit $status
