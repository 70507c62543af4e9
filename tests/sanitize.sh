#!/usr/bin/env bash
# The whole test suite under AddressSanitizer + UndefinedBehaviorSanitizer (docs/fuzzing.md).
#   tests/sanitize.sh [BUILD_DIR]      (default build-asan beside the sources)
# g++ with RADAR_SANITIZE=ON; a UB finding aborts the test, a leak in project code fails it.
set -euo pipefail
src=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$src/build-asan}
# Left to the normal build: the two slowest tests, which under ASan would take ~3 and ~2
# minutes of the CI's budget and run code the rest of the suite runs too (the 10^8-sample
# recording is the pipeline over a long file; the bench is every rung, each tested on short
# runs); and the three scripts that judge real-time behaviour (a recorder keeping up with a
# paced server, kills at given moments, a live view drawing while a drop is tracked), whose
# timings ASan's 2-3x slow-down breaks; their code runs under ASan in the Catch tests of
# tests/daq (server, recorder, online tracker). The browser test too (a paced server and a
# browser's timeouts): tests/daq's Catch cases drive the same dashboard code over HTTP and
# WebSocket under ASan. The install test too: it installs, packages and rebuilds against the
# release tree, whose code the rest of the suite runs under ASan. And the coverage tests (the
# uncertainty's over 400 simulated runs, the drag law's, the independent generator's: each
# pipeline and drag test runs their code under ASan on one run each) and the LIGGGHTS run (the
# engine is no code of ours; the reading of its output runs in the DEM tests under ASan).
exclude='^(Stability: a 10.8-sample recording|cli: bench$|daq: (record_kill|serve_record|watch)$|browser: |install: |Uncertainty: the sigmas|reference: the sigmas cover|DragFit: (the sigmas|with the joint fit|a release at the surface gives gamma)|cli: dem_run$)'

# -O1 -g1: what ASan is meant for (readable stacks with lines), and the heavy Ceres/Eigen
# translation units compile much faster than at -O2 -g. Asserts stay on (no NDEBUG): the
# programmer-error checks are part of what this build is for.
cmake -S "$src" -B "$build" -DRADAR_SANITIZE=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1" "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O1 -g1" >/dev/null
cmake --build "$build" -j2
# detect_leaks: on by default on x86-64 Linux, said here so that nobody wonders.
# Suppressions: third-party leaks only (each explained in the file).
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:strict_string_checks=1"
export LSAN_OPTIONS="suppressions=$src/tests/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
ctest --test-dir "$build" --output-on-failure -j2 -E "$exclude"
