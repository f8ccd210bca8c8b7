#!/usr/bin/env bash
# Builds with the tests and runs the whole suite through ctest. Tests that
# need NanoTrack models or the real sequences find them through
# MOTIONTRACK_MODELS / MOTIONTRACK_DATA or ../shared, and skip with a
# message when neither exists.
#   scripts/test.sh [BUILD_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DMOTIONTRACK_BUILD_TESTS=ON
cmake --build "$build"
ctest --test-dir "$build" --output-on-failure -j "$(nproc)"
