// The web gateway benchmark, run by
// scripts/benchmark-web.sh. One server (--source=synthetic: the built-in
// scene with 3 targets; --source=clip: the real 640×480 clip with 2; 25
// fps, paced in real time; NCC detector, so that the pipeline keeps real
// time on a small machine and the gateway's share is visible) and one
// gateway, both on
// 127.0.0.1 and a DDS domain of their own; previews 640×480 at 10 fps.
//  A. capture-to-browser latency: headless chromium draws the stream for
//     `latencySeconds`; each drawn picture's latency is the time it was
//     drawn (after JPEG decode) minus its capture time.
//  B. viewers: 0, 1, 10, 50 WebSocket viewers (motiontrack-web-load), then
//     0 again: the pipeline's fps (server /metrics), gateway and server CPU,
//     pictures per viewer, receive latency.
// Prints JSON to stdout.
import { execFile } from 'node:child_process';
import { existsSync, readFileSync } from 'node:fs';
import { join } from 'node:path';
import { promisify } from 'node:util';
import { build, env, launchBrowser, repo, startStack, stopStack } from './harness.mjs';

const run = promisify(execFile);
const args = Object.fromEntries(process.argv.slice(2).map((a) => a.replace(/^--/, '').split('=')));
const windowSeconds = Number(args.seconds || 20);
const latencySeconds = Number(args['latency-seconds'] || 40);
const viewerCounts = (args.viewers || '0,1,10,50,0').split(',').map(Number);

function dataDir() {
  for (const d of [process.env.MOTIONTRACK_DATA, join(repo, '../shared/data')])
    if (d && existsSync(join(d, 'multi/tud_stadtmitte_a/gt.txt'))) return d;
  return null;
}

// The real clip as an image folder, looping, with the two smallest
// pedestrians of frame 1 as targets (NCC's cost grows with the box; on a
// 2-core machine the clip's PNG decode already takes 17 ms a frame, and
// the pipeline must keep real time with room to spare for the viewer
// measurement to mean anything).
function clipStream(data) {
  const dir = join(data, 'multi/tud_stadtmitte_a');
  const rows = readFileSync(join(dir, 'gt.txt'), 'utf8').trim().split('\n').map((l) => l.split(',').map(Number));
  const first = rows.filter((r) => r[0] === 1).sort((a, b) => a[4] * a[5] - b[4] * b[5]).slice(0, 2);
  const targets = first.map((r) => {
    const x = Math.max(0, r[2]), y = Math.max(0, r[3]);
    const w = Math.min(640 - x, r[4]), h = Math.min(480 - y, r[5]);
    return `      - box: [${x}, ${y}, ${w}, ${h}]\n        label: person-${r[1]}`;
  });
  return { yaml: `    uri: ${dir}\n    kind: folder\n    realtime: true\n    loop: true\n    fps: 25\n    targets:\n${targets.join('\n')}\n`,
           name: 'tud_stadtmitte_a (real, 640x480 PNG frames)', targets: first.length };
}

const quantile = (v, q) => {
  if (!v.length) return null;
  const s = [...v].sort((a, b) => a - b);
  return s[Math.min(s.length - 1, Math.floor(q * s.length))];
};

async function load(stack, viewers, seconds) {
  const { stdout } = await run(join(build, 'tools/motiontrack-web-load'), [
    '--port', String(stack.port), '--stream', stack.stream, '-n', String(viewers), '--seconds', String(seconds),
    '--warmup', '3', '--metrics-port', String(stack.metricsPort),
    '--pid', String(stack.gateway.pid), '--pid', String(stack.server.pid)], { env: env(), timeout: (seconds + 60) * 1000 });
  const r = JSON.parse(stdout);
  return {
    viewers,
    pipeline_fps: r.pipeline_fps,
    gateway_cpu_percent: r.cpu[0].cpu_percent,
    server_cpu_percent: r.cpu[1].cpu_percent,
    load_cpu_percent: r.cpu[2].cpu_percent, // the viewers themselves (motiontrack-web-load)
    pictures_per_viewer_fps_min: r.pictures_per_viewer_fps_min,
    receive_latency_ms_p50: r.receive_latency_ms_p50,
    receive_latency_ms_p99: r.receive_latency_ms_p99,
    megabytes_per_s: r.megabytes_per_s,
    viewers_closed: r.viewers_closed,
  };
}

// --source=synthetic (default: the built-in scene, which leaves this
// benchmark's 2-core machine headroom) or --source=clip (the real clip).
const data = dataDir();
const clip = args.source === 'clip' ? (data ? clipStream(data) : null) : null;
if (args.source === 'clip' && !clip) throw new Error('--source=clip: the data folder (MOTIONTRACK_DATA or ../shared/data) is missing');
const stack = await startStack({ stream: `bench-${process.pid}`, targets: 3, metrics: true, streamYaml: clip ? clip.yaml : null });
const result = { source: clip ? clip.name : 'synthetic 640x480 (the built-in scene)', detector: 'ncc',
                 targets: clip ? clip.targets : 3,
                 preview: { width: 640, height: 480, fps: 10, quality: 70 } };
try {
  // A: the browser.
  const browser = await launchBrowser();
  const page = await browser.newPage();
  await page.goto(stack.url);
  await page.waitForFunction((id) => (window.motiontrack.stats()[id] || {}).drawnSeq > 0, stack.stream, { timeout: 30000 });
  await page.evaluate((id) => {
    const s = window.motiontrack.state.streams.get(id);
    s.latencies.length = 0;
    s.latencyParts.length = 0;
  }, stack.stream);
  const during = load(stack, 0, latencySeconds); // the pipeline's fps and CPU meanwhile
  await page.waitForTimeout(latencySeconds * 1000);
  const { latencies: lat, latencyParts: parts } = await page.evaluate((id) => window.motiontrack.stats()[id], stack.stream);
  const probe = await during;
  await browser.close();
  result.browser = {
    seconds: latencySeconds,
    pictures: lat.length,
    drawn_fps: lat.length / latencySeconds,
    latency_ms_p50: quantile(lat, 0.5),
    latency_ms_p99: quantile(lat, 0.99),
    latency_ms_max: quantile(lat, 1),
    // p50 of each leg: capture → preview written (pipeline + JPEG), → gateway (DDS), → drawn
    leg_ms_p50: {
      server: quantile(parts.map((p) => p[0]), 0.5),
      dds: quantile(parts.map((p) => p[1]), 0.5),
      gateway_to_drawn: quantile(parts.map((p) => p[2]), 0.5),
    },
    pipeline_fps: probe.pipeline_fps,
    gateway_cpu_percent: probe.gateway_cpu_percent,
  };
  // B: WebSocket viewers.
  result.viewers = [];
  for (const n of viewerCounts) result.viewers.push(await load(stack, n, windowSeconds));
  const base = result.viewers.filter((r) => r.viewers === 0);
  const baseFps = base.reduce((a, r) => a + r.pipeline_fps, 0) / base.length;
  const baseCpu = base.reduce((a, r) => a + r.gateway_cpu_percent, 0) / base.length;
  for (const r of result.viewers) {
    r.fps_ratio = r.pipeline_fps / baseFps;
    if (r.viewers > 0) r.gateway_cpu_percent_per_viewer = (r.gateway_cpu_percent - baseCpu) / r.viewers;
  }
} finally {
  await stopStack(stack);
}
console.log(JSON.stringify(result, null, 2));
