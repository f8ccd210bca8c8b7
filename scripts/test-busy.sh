#!/usr/bin/env bash
# The test suite on a busy machine: scripts/test.sh run ROUNDS times in a
# row while a second build of the project keeps every core busy and
# unrelated DDS participants (motiontrack-server on the loopback profile)
# publish on the domains the tests use (0, the DDS tests' default; 63, the
# security test's; 42, the lab's). Each round's time and result are
# printed; the first failure stops it.
#   scripts/test-busy.sh [ROUNDS (2)] [BUILD_DIR (build)]
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${1:-2}
build=${2:-build}
work=$(mktemp -d /tmp/motiontrack-busy-XXXXXX)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -- "-$p" 2> /dev/null || kill "$p" 2> /dev/null || true; done
  wait 2> /dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT

# The load: the whole project built again and again, as many jobs as cores.
cmake -S . -B "$work/load" -G Ninja -DCMAKE_BUILD_TYPE=Release -DMOTIONTRACK_BUILD_TESTS=ON > /dev/null
setsid bash -c "while true; do ninja -C '$work/load' -t clean > /dev/null; ninja -C '$work/load' -j $(nproc) > /dev/null 2>&1 || true; done" &
pids+=($!)

# The unrelated participants: servers on the machine's own loopback.
cmake --build "$build" --target motiontrack-server > /dev/null
for domain in 0 63 42; do
  cat > "$work/server-$domain.yaml" << YAML
server:
  name: unrelated-$domain
  exit_when_done: false
  log_interval_s: 0
metrics:
  enabled: false
dds:
  domain: $domain
detector:
  kind: ncc
streams:
  - id: unrelated-$domain
    uri: synthetic
    realtime: true
    loop: true
YAML
  setsid "$build/server/motiontrack-server" --config "$work/server-$domain.yaml" \
    > "$work/server-$domain.log" 2>&1 &
  pids+=($!)
done
sleep 5
for domain in 0 63 42; do
  grep -q "publishing on domain $domain" "$work/server-$domain.log" ||
    { echo "test-busy: the unrelated server on domain $domain did not start" >&2; exit 1; }
done

for ((round = 1; round <= rounds; ++round)); do
  start=$(date +%s)
  log=/tmp/test-busy-round-$round.log
  if bash scripts/test.sh "$build" > "$log" 2>&1; then
    echo "test-busy: round $round passed in $(($(date +%s) - start)) s (log: $log)"
  else
    echo "test-busy: round $round FAILED after $(($(date +%s) - start)) s; its log:" >&2
    grep -E "FAILED|Failure|\*\*\*" "$log" | head -40 >&2
    echo "(whole log: $log)" >&2
    exit 1
  fi
done
