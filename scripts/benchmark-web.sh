#!/usr/bin/env bash
# The web gateway benchmark: capture-to-browser latency
# in headless chromium, and 0/1/10/50 WebSocket viewers against the
# pipeline's fps and the gateway's CPU, on the synthetic scene and (when the
# data is there) the real 640×480 clip. Writes benchmarks/web.json and
# benchmarks/web.txt with the machine and date. Run it on an otherwise idle
# machine; everything stays on 127.0.0.1 and a DDS domain of its own.
#   scripts/benchmark-web.sh [BUILD_DIR [benchmark.mjs options...]]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
for bin in server/motiontrack-server web/motiontrack-web tools/motiontrack-web-load; do
  [[ -x $build/$bin ]] || { echo "build first: $build/$bin not found" >&2; exit 1; }
done
export MOTIONTRACK_BUILD=$PWD/$build
export CYCLONEDDS_URI=${CYCLONEDDS_URI:-file://$PWD/configs/cyclonedds-loopback.xml}
out=benchmarks
mkdir -p "$out"
{
  echo "date: $(date -u +%Y-%m-%dT%H:%MZ)"
  echo "machine: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores, $(free -g | awk '/Mem:/{print $2}') GiB"
  echo "chromium: $(/usr/bin/chromium --version 2>/dev/null || echo missing)"
  echo "commit: $(git rev-parse --short HEAD 2>/dev/null || echo unknown)"
} > "$out/web.txt"
cat "$out/web.txt"
node web/tests/benchmark.mjs --source=synthetic "${@:2}" > "$out/web-synthetic.json"
if [[ -d ${MOTIONTRACK_DATA:-../shared/data}/multi/tud_stadtmitte_a ]]; then
  node web/tests/benchmark.mjs --source=clip "${@:2}" > "$out/web-clip.json"
fi
python3 scripts/benchmark-web-table.py "$out"/web-*.json | tee -a "$out/web.txt"
python3 - "$out" <<'PY'
import json, sys, glob, os
out = sys.argv[1]
runs = {os.path.basename(p)[4:-5]: json.load(open(p)) for p in sorted(glob.glob(f"{out}/web-*.json"))}
meta = dict(l.split(": ", 1) for l in open(f"{out}/web.txt").read().splitlines()[:4])
json.dump({"meta": meta, "runs": runs}, open(f"{out}/web.json", "w"), indent=2)
PY
rm -f "$out"/web-synthetic.json "$out"/web-clip.json
