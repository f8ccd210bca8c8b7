#!/usr/bin/env bash
# DDS across a link: the DDS benchmark with its publisher on one
# host of a lab (scripts/netlab.sh) and its subscriber on another, over the
# network profile: FrameTracks latency with 1, 16 and 128 tracks at 100
# samples/s and the sustained rate with 128, without and with DDS Security.
# Writes benchmarks/dds-lab-{plain,secure}.json and dds-lab.txt. Root only.
#   scripts/benchmark-dds-lab.sh [BUILD_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
bench="$PWD/$build/tools/motiontrack-dds-bench"
[[ -x $bench ]] || { echo "build first: $bench not found" >&2; exit 1; }
lab=mtddsb
scripts/netlab.sh up "$lab" 2
security=$(mktemp -d)
trap 'scripts/netlab.sh down "$lab"; rm -rf "$security"' EXIT
bash scripts/make-dds-security.sh "$security/site" > /dev/null
export CYCLONEDDS_URI=file://$PWD/configs/cyclonedds-network.xml
{
  echo "date: $(date -u +%Y-%m-%dT%H:%MZ)"
  echo "machine: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores"
  echo "commit: $(git rev-parse --short HEAD 2>/dev/null || echo unknown)"
  echo "link: veth pair through a bridge, two network namespaces ($lab-h1 -> $lab-h2)"
  for mode in plain secure; do
    extra=()
    [[ $mode == secure ]] && extra=(--security "$security/site")
    echo "== $mode"
    scripts/netlab.sh exec "$lab" 1 "$bench" --seconds 4 --rate 100 --subscriber-netns "$lab-h2" \
      "${extra[@]}" --json "benchmarks/dds-lab-$mode.json" 2>&1 | grep -v '^\['
  done
} | tee benchmarks/dds-lab.txt
