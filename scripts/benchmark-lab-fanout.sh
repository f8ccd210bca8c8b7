#!/usr/bin/env bash
# Several hosts, one gateway: 4 servers on 4 hosts of a
# lab (scripts/netlab.sh), 4 synthetic streams each (NCC, 320x240, 25 fps,
# one target), one web gateway on a fifth host, and 10 WebSocket viewers
# there, each subscribed to all 16 streams with every frame's tracks
# (all_tracks: the page gets a picture's tracks only). Over a 40 s window it reports,
# per stream, the pipeline's rate and the least any viewer got of it
# (target: every viewer keeps every stream's rate, within 5 %).
# Writes benchmarks/lab-fanout.json. Root only.
#   scripts/benchmark-lab-fanout.sh [BUILD_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
root=$PWD
for b in server/motiontrack-server web/motiontrack-web tools/motiontrack-web-load; do
  [[ -x $build/$b ]] || { echo "build first: $build/$b not found" >&2; exit 1; }
done
lab=mtfan
domain=46
port=8094
work=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2> /dev/null || true; done
  wait 2> /dev/null || true
  scripts/netlab.sh down "$lab"
  rm -rf "$work"
}
scripts/netlab.sh up "$lab" 5
trap cleanup EXIT
network=$root/configs/cyclonedds-network.xml
streams=()
for h in 1 2 3 4; do
  {
    printf 'server:\n  exit_when_done: false\n  log_interval_s: 0\n'
    printf 'metrics:\n  enabled: false\n'
    printf 'dds:\n  config: %s\n  domain: %d\n' "$network" "$domain"
    printf 'detector:\n  kind: ncc\n'
    printf 'streams:\n'
    for k in 1 2 3 4; do
      printf '  - id: h%d-cam%d\n    uri: synthetic\n    loop: true\n' "$h" "$k"
      printf '    synthetic:\n      width: 320\n      height: 240\n      targets: 1\n'
      printf '      seed: %d\n' "$((h * 10 + k))"
      streams+=("--stream" "h$h-cam$k")
    done
  } > "$work/h$h.yaml"
  scripts/netlab.sh exec "$lab" "$h" "$root/$build/server/motiontrack-server" \
    --config "$work/h$h.yaml" > "$work/h$h.log" 2>&1 &
  pids+=($!)
done
scripts/netlab.sh exec "$lab" 5 "$root/$build/web/motiontrack-web" --port "$port" \
  --domain "$domain" --dds-config "$network" > "$work/gateway.log" 2>&1 &
pids+=($!)
# Every stream live in the gateway before the window.
for _ in $(seq 1 120); do
  live=$(scripts/netlab.sh exec "$lab" 5 curl -s "http://127.0.0.1:$port/api/streams" |
    grep -o '"state":"live"' | wc -l || true)
  [[ $live -ge 16 ]] && break
  sleep 1
done
echo "streams live in the gateway: $live of 16"
result=$(scripts/netlab.sh exec "$lab" 5 "$root/$build/tools/motiontrack-web-load" --port "$port" \
  -n 10 --seconds 40 --warmup 5 --all-tracks "${streams[@]}")
python3 - "$result" > benchmarks/lab-fanout.json << 'EOF'
import json, subprocess, sys, datetime, os
r = json.loads(sys.argv[1])
cpu = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
model = next((l.split(":", 1)[1].strip() for l in cpu.splitlines() if l.startswith("Model name")), "?")
rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
shares = [s["least_viewer_share"] for s in r["streams"]]
out = {
    "date": datetime.datetime.utcnow().strftime("%Y-%m-%dT%H:%MZ"),
    "machine": f"{model}, {os.cpu_count()} cores (all 5 hosts share them)",
    "commit": rev,
    "setup": "4 servers x 4 synthetic 320x240 streams (NCC, 1 target) on 4 lab hosts; "
             "gateway and 10 viewers (each subscribed to all 16, all_tracks) on a fifth",
    "least_viewer_share_min": min(shares),
    "streams_within_5_percent": sum(1 for s in shares if s >= 0.95),
    # A viewer the gateway closed during the window makes the shares
    # meaningless: such a run is not a result.
    "viewers_closed_in_window": r.get("viewers_closed", 0),
    "result": r,
}
print(json.dumps(out, indent=1))
EOF
python3 -c "
import json; d = json.load(open('benchmarks/lab-fanout.json'))
print('least share of any stream by any viewer: %.3f; streams within 5%%: %d of 16' %
      (d['least_viewer_share_min'], d['streams_within_5_percent']))
r = d['result']
print('gateway: %.1f frames/s from DDS, %.1f texts/s sent to viewers, %.1f dropped for viewers behind; pipelines %.1f fps in all; a viewer received %.1f texts/s (median)' %
      (r.get('gateway_frames_per_s', 0), r.get('gateway_texts_sent_per_s', 0),
       r.get('gateway_texts_dropped_per_s', 0),
       sum(s['pipeline_fps'] for s in r['streams']), r.get('texts_per_viewer_per_s_median', 0)))
if d['viewers_closed_in_window']:
    print('NOT A RESULT: %d viewers were closed during the window' % d['viewers_closed_in_window'])
for s in d['result']['streams']:
    print('  %-10s pipeline %.1f fps, least viewer %.1f fps' % (s['stream'], s['pipeline_fps'], s['frames_per_viewer_fps_min']))
"
