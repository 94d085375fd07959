#!/usr/bin/env bash
# Configure and build into build/ (binaries in build/bin/). Environment:
#   RIG_BUILD_DIR (default build), RIG_WERROR=1 (warnings as errors), RIG_SANITIZE=1 (ASan+UBSan),
#   RIG_FUZZ=1 (libFuzzer targets, needs clang), RIG_BENCH=0 (skip benchmarks), RIG_JOBS (default: nproc).
#   ccache is used when installed (RIG_CCACHE=0 turns it off): it is a developer convenience, CI's
#   fresh machine has none and builds the same.
set -euo pipefail
cd "$(dirname "$0")/.."
dir=${RIG_BUILD_DIR:-build}
args=(-G Ninja -DCMAKE_BUILD_TYPE=${RIG_BUILD_TYPE:-Release}
      -DRIG_WARNINGS_AS_ERRORS=$([ "${RIG_WERROR:-0}" = 1 ] && echo ON || echo OFF)
      -DRIG_SANITIZE=$([ "${RIG_SANITIZE:-0}" = 1 ] && echo ON || echo OFF)
      -DRIG_BUILD_FUZZERS=$([ "${RIG_FUZZ:-0}" = 1 ] && echo ON || echo OFF)
      -DRIG_BUILD_BENCH=$([ "${RIG_BENCH:-1}" = 1 ] && echo ON || echo OFF))
if [ "${RIG_CCACHE:-1}" = 1 ] && command -v ccache >/dev/null 2>&1; then
  args+=(-DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
fi
cmake -S . -B "$dir" "${args[@]}" >/dev/null
cmake --build "$dir" -j "${RIG_JOBS:-$(nproc)}"
