#!/usr/bin/env bash
# CI: the fuzz build (clang, RADAR_FUZZ=ON) and a bounded run of every target
# (docs/fuzzing.md).   tests/fuzz/ci.sh [BUILD_DIR] [SECONDS per target, default 45]
set -euo pipefail
src=$(cd "$(dirname "$0")/../.." && pwd)
build=${1:-$src/build-fuzz}
seconds=${2:-45}
cmake -S "$src" -B "$build" -DRADAR_FUZZ=ON -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ >/dev/null
cmake --build "$build" -j2
"$src/tests/fuzz/run.sh" "$build" "$seconds"
