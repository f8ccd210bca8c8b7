#!/usr/bin/env bash
# The DDS benchmark: FrameTracks publish-to-receive
# latency with 1, 16 and 128 tracks next to ddsperf ping-pong, in one run,
# on the loopback-only configuration; at 100 samples/s (a few streams' frame
# rate) and at 4000/s (a hot path, as ddsperf's ping-pong is). Writes
# benchmarks/dds-100hz.json, dds-4000hz.json and dds.txt. Then the same
# with DDS Security (the files of scripts/make-dds-security.sh in
# a scratch folder; publisher "server", subscriber "viewer"): dds-secure-*.json.
#   scripts/benchmark-dds.sh [BUILD_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
bench="$build/tools/motiontrack-dds-bench"
[[ -x $bench ]] || { echo "build first: $bench not found" >&2; exit 1; }
export CYCLONEDDS_URI=${CYCLONEDDS_URI:-file://$PWD/configs/cyclonedds-loopback.xml}
{
  echo "date: $(date -u +%Y-%m-%dT%H:%MZ)"
  echo "machine: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores"
  echo "cyclonedds: $(dpkg-query -W -f='${Version}' cyclonedds-dev 2>/dev/null)"
  echo "commit: $(git rev-parse --short HEAD 2>/dev/null || echo unknown)"
  echo "CYCLONEDDS_URI: $CYCLONEDDS_URI"
  for rate in 100 4000; do
    echo "== $rate samples/s"
    "$bench" --seconds 4 --rate "$rate" --json "benchmarks/dds-${rate}hz.json" 2>&1 | grep -v '^\['
  done
  security=$(mktemp -d)
  bash scripts/make-dds-security.sh "$security/site" > /dev/null
  for rate in 100 4000; do
    echo "== $rate samples/s, DDS Security (discovery and liveliness encrypted, tracks signed)"
    "$bench" --seconds 4 --rate "$rate" --security "$security/site" \
      --json "benchmarks/dds-secure-${rate}hz.json" 2>&1 | grep -v '^\['
  done
  rm -rf "$security"
} | tee benchmarks/dds.txt
