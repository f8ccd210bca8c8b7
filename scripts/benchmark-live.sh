#!/usr/bin/env bash
# The live pipeline benchmark: motiontrack-bench on a
# real 640×480 clip encoded to H.264, N streams × M targets paced in real
# time. Writes benchmarks/live.json and benchmarks/live.txt with the
# machine and date. Run it on an otherwise idle machine.
#   scripts/benchmark-live.sh [BUILD_DIR [motiontrack-bench options...]]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
bench="$build/tools/motiontrack-bench"
[[ -x $bench ]] || { echo "build first: $bench not found" >&2; exit 1; }
out=benchmarks
mkdir -p "$out"
{
  echo "date: $(date -u +%Y-%m-%dT%H:%MZ)"
  echo "machine: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores, $(free -g | awk '/Mem:/{print $2}') GiB"
  echo "opencv: $(pkg-config --modversion opencv4)"
  echo "commit: $(git rev-parse --short HEAD 2>/dev/null || echo unknown)"
} > "$out/live.txt"
"$bench" --json "$out/live.json" "${@:2}" 2>&1 | grep -v '^\[\(h264\|mpeg4\|libx264\|mov\)' | tee -a "$out/live.txt"
