#!/usr/bin/env bash
# The README's second command: set up, build, and run the whole test suite with CTest.
# RIG_SANITIZE=1 builds into build-asan/ with ASan+UBSan instead.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
if [ "${RIG_SANITIZE:-0}" = 1 ]; then
  # Benchmarks measure the release build; the sanitizer build only needs what the tests run.
  export RIG_BUILD_DIR=${RIG_BUILD_DIR:-build-asan} RIG_BUILD_TYPE=Sanitize RIG_BENCH=0
  # clang (installed by setup.sh for the fuzz targets) builds it: at -O0 it compiles ASan+UBSan
  # code in a third of GCC's -O1 time (CMakeLists.txt "Sanitize"). CC/CXX override.
  if [ -z "${CXX:-}" ] && command -v clang++ >/dev/null 2>&1; then
    export CC=clang CXX=clang++
  fi
fi
dir=${RIG_BUILD_DIR:-build}
scripts/build.sh
# Two tests per core: most of them wait on a process, a pty or a timer (the suite uses about half
# of the CPU at one per core; docs/performance.md "Build and CI"). RIG_TEST_JOBS overrides.
ctest --test-dir "$dir" --output-on-failure -j "${RIG_TEST_JOBS:-$((2 * $(nproc)))}" ${RIG_CTEST_ARGS:-}
