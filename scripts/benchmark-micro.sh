#!/usr/bin/env bash
# Small single-unit timings (tools/motiontrack_microbench.cpp, Google
# Benchmark): the synthetic scene's start and frame cost, the in-memory Clip
# rewrite of the shipped heads. Medians of 5 repetitions, written to
# benchmarks/micro.json with the machine and date Google Benchmark records.
#   scripts/benchmark-micro.sh [BUILD_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release > /dev/null
cmake --build "$build" --target motiontrack-microbench
"$build/tools/motiontrack-microbench" --benchmark_repetitions=5 \
  --benchmark_report_aggregates_only=true --benchmark_format=json > benchmarks/micro.json
python3 - <<'PY'
import json
j = json.load(open("benchmarks/micro.json"))
print(f"{j['context']['date']}, {j['context']['num_cpus']} CPUs")
for b in j["benchmarks"]:
    if b.get("aggregate_name") == "median":
        print(f"{b['run_name']:<32} {b['real_time']:10.3f} {b['time_unit']} (median)")
PY
