#!/usr/bin/env bash
# README command 2 (and .ci/run): install what is missing, build, run the whole test suite with ctest,
# run it under AddressSanitizer + UndefinedBehaviorSanitizer (any report fails), run every libFuzzer target for
# a bounded time (scripts/fuzz.sh; any finding fails), and last the Release suite, so the last line printed
# is ctest's summary. NAOGRASP_SKIP_SANITIZERS=1 skips the sanitizer pass, NAOGRASP_SKIP_FUZZ=1 the fuzzing,
# NAOGRASP_FUZZ_SECONDS sets the seconds per fuzz target (default 20).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
bash "$here/scripts/install-deps.sh"

release=${NAOGRASP_BUILD_DIR:-$here/build}
NAOGRASP_BUILD_DIR=$release bash "$here/scripts/build.sh"

if [[ "${NAOGRASP_SKIP_SANITIZERS:-0}" != "1" ]]; then
  # The sanitizer pass needs no benchmarks; it runs first so that the last line printed is the summary of
  # the full Release suite below.
  asan=${NAOGRASP_ASAN_DIR:-$here/build-asan}
  # -g1 (line tables, which is all a sanitizer report needs) instead of -g: a third less compile time.
  NAOGRASP_BUILD_DIR=$asan bash "$here/scripts/build.sh" -DNAOGRASP_SANITIZE=ON -DNAOGRASP_BUILD_BENCH=OFF \
    -DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O2 -g1 -DNDEBUG"
  echo "== test suite under AddressSanitizer + UndefinedBehaviorSanitizer =="
  (cd "$asan" && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
     NAOGRASP_SANITIZED=1 ctest --output-on-failure --parallel "$(nproc)" --timeout 1800)
fi

if [[ "${NAOGRASP_SKIP_FUZZ:-0}" != "1" ]]; then
  # One clang build of the modules and every target (built together, once), then each target in turn.
  echo "== fuzzing: every target for ${NAOGRASP_FUZZ_SECONDS:-20} s =="
  NAOGRASP_FUZZ_DIR=${NAOGRASP_FUZZ_DIR:-$here/build-fuzz} bash "$here/scripts/fuzz.sh" "${NAOGRASP_FUZZ_SECONDS:-20}"
fi

echo "== test suite (Release) =="
cd "$release"
ctest --output-on-failure --parallel "$(nproc)" --timeout 1200
