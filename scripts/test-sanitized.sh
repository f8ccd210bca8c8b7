#!/usr/bin/env bash
# The whole ctest suite under AddressSanitizer and UndefinedBehaviorSanitizer
# (MOTIONTRACK_SANITIZE=ON), with ../shared when it is there, like
# scripts/test.sh's first step. Any ASan, LeakSanitizer or UBSan report
# fails the test it happens in. Not part of .ci/run: the third build and a
# suite several times slower would take CI past its 45 minutes on a fresh
# clone; run it before every stop.
#   scripts/test-sanitized.sh [BUILD_DIR (build-asan)] [ctest args...]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build-asan}
shift $(( $# > 0 ? 1 : 0 ))
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DMOTIONTRACK_BUILD_TESTS=ON \
  -DMOTIONTRACK_SANITIZE=ON > /dev/null
cmake --build "$build"
# abort_on_error: a report is a failed test, not a line in a passing one.
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1
export LSAN_OPTIONS=suppressions=$PWD/tests/lsan.supp
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
export CYCLONEDDS_URI=${CYCLONEDDS_URI:-file://$PWD/configs/cyclonedds-loopback.xml}
ctest --test-dir "$build" --output-on-failure -j "$(nproc)" "$@" \
  2>&1 | tee "$build/sanitized-summary.txt" | tail -40
echo "test-sanitized.sh: ASan + UBSan suite clean"
