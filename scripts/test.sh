#!/usr/bin/env bash
# The whole test suite (what .ci/run runs):
# 1. a Release build with the tests, every test through ctest;
# 2. a ThreadSanitizer build of the concurrency tests (the rings, the live
#    pipeline with 4 streams × 4 targets through every stage, and the web
#    gateway with its viewers, DDS listeners and HTTP threads), which fails
#    on any race report;
# 3. the libFuzzer targets (tests/fuzz), 20 s each.
# Every test runs on a fresh clone (models in models/, footage written by
# the tests). Where real clips are found (MOTIONTRACK_DATA or ../shared),
# the footage tests are also listed and run on them.
#   scripts/test.sh [BUILD_DIR]        (TSan build: BUILD_DIR-tsan)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DMOTIONTRACK_BUILD_TESTS=ON
cmake --build "$build"
ctest --test-dir "$build" --output-on-failure -j "$(nproc)"

tsan="$build-tsan"
cmake -S . -B "$tsan" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DMOTIONTRACK_BUILD_TESTS=ON \
  -DMOTIONTRACK_TSAN=ON
cmake --build "$tsan" --target test_spsc_ring test_live_pipeline test_live_auto_targets \
  test_web_gateway
export TSAN_OPTIONS="suppressions=$PWD/tests/tsan.supp halt_on_error=1 exitcode=66"
# NCC rather than NanoTrack: MotionTrack's own code on both sides of every
# hand-over, and a run TSan's slowdown keeps short. Left out: the drop test
# (under TSan the synthetic camera itself is too slow to overrun anything)
# and the real-sequence repeat of the determinism test (the same code paths
# as the synthetic one, on data that is slow to track under TSan).
export MOTIONTRACK_TEST_DETECTOR=ncc
"$tsan/tests/test_spsc_ring"
"$tsan/tests/test_live_pipeline" --gtest_filter='-*LiveSourceDrops*:*LivePipelineOn*'
"$tsan/tests/test_live_auto_targets"
CYCLONEDDS_URI=${CYCLONEDDS_URI:-file://$PWD/configs/cyclonedds-loopback.xml} "$tsan/tests/test_web_gateway"
echo "test.sh: ThreadSanitizer run clean"

# 3. Every parser that takes outside input, fuzzed for 20 s each with
#    libFuzzer, ASan and UBSan (scripts/fuzz.sh; the benchmark run gives
#    each 10 minutes). Any crash, leak, hang or sanitizer report fails it.
bash scripts/fuzz.sh "${MOTIONTRACK_FUZZ_SECONDS:-20}" "$build-fuzz"
