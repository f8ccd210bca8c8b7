#!/usr/bin/env bash
# Watch MotionTrack in a browser: motiontrack-server on configs/demo.yaml
# (the synthetic scene, looping, with masks) and motiontrack-web on
# configs/web.yaml, both on 127.0.0.1. Open the printed address; Ctrl-C
# stops both. Build first (scripts/setup.sh).
#   scripts/web-demo.sh [BUILD_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
export CYCLONEDDS_URI=${CYCLONEDDS_URI:-file://$PWD/configs/cyclonedds-loopback.xml}
"$build/server/motiontrack-server" --config configs/demo.yaml --check
"$build/server/motiontrack-server" --config configs/demo.yaml --log-level warn &
server=$!
trap 'kill $server 2>/dev/null; wait $server 2>/dev/null' EXIT
echo "web-demo: open http://127.0.0.1:8080/ (Ctrl-C stops)"
"$build/web/motiontrack-web" --config configs/web.yaml
