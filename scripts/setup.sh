#!/usr/bin/env bash
# One command for a fresh Debian machine: install the packages, build, and
# run the main job on its built-in default: motiontrack-server with
# configs/default.yaml, the synthetic scene (three targets under camera
# shake and pan) paced at 25 fps like a camera, for 10 s, with /metrics on
# 127.0.0.1:9464. Needs no files from anywhere: NanoTrack's models are in
# models/ (MOTIONTRACK_MODELS names another folder); the log says which
# detector runs and why.
#   scripts/setup.sh [BUILD_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
bash scripts/install-deps.sh
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build "$build"
"$build/server/motiontrack-server" --config configs/default.yaml
