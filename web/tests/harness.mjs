// Starts what a browser test or benchmark needs, all on 127.0.0.1 and on a
// DDS domain of its own (loopback-only Cyclone DDS): a motiontrack-server
// on a config written here, a motiontrack-web gateway on a free port, and
// Debian's chromium through playwright-core (never a downloaded browser).
import { spawn, spawnSync, execFile } from 'node:child_process';
import { mkdtempSync, writeFileSync, existsSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, resolve, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';

export const repo = resolve(dirname(fileURLToPath(import.meta.url)), '../..');
export const build = resolve(process.env.MOTIONTRACK_BUILD || join(repo, 'build'));
export const chromiumPath = process.env.MOTIONTRACK_CHROMIUM || '/usr/bin/chromium';
const loopback = `file://${join(repo, 'configs/cyclonedds-loopback.xml')}`;

export function env() {
  return { ...process.env, CYCLONEDDS_URI: process.env.CYCLONEDDS_URI || loopback };
}

// Why the browser tests cannot run here, or null when they can.
export function missing() {
  for (const bin of ['server/motiontrack-server', 'web/motiontrack-web', 'client/motiontrack-client'])
    if (!existsSync(join(build, bin))) return `${join(build, bin)} is not built`;
  if (!existsSync(chromiumPath)) return `${chromiumPath} is missing (scripts/install-deps.sh installs chromium)`;
  if (!existsSync(join(repo, 'web/node_modules/playwright-core')))
    return 'web/node_modules/playwright-core is missing (scripts/install-deps.sh runs npm ci in web/)';
  return null;
}

// A process whose output is kept, with a promise for a line matching re.
function start(cmd, args, name, childEnv = env()) {
  const child = spawn(cmd, args, { env: childEnv, stdio: ['ignore', 'pipe', 'pipe'] });
  child.output = '';
  const waiters = [];
  const onData = (d) => {
    child.output += d.toString();
    for (const w of waiters) {
      const m = child.output.match(w.re);
      if (m) w.resolve(m);
    }
  };
  child.stdout.on('data', onData);
  child.stderr.on('data', onData);
  child.waitFor = (re, ms = 30000) => new Promise((resolveFn, reject) => {
    const m = child.output.match(re);
    if (m) return resolveFn(m);
    const t = setTimeout(() => reject(new Error(`${name}: no ${re} within ${ms} ms; output:\n${child.output}`)), ms);
    waiters.push({ re, resolve: (v) => { clearTimeout(t); resolveFn(v); } });
    child.on('exit', (code) => reject(new Error(`${name} exited (${code}) before ${re}; output:\n${child.output}`)));
  });
  return child;
}

export function stop(child) {
  return new Promise((res) => {
    if (!child || child.exitCode !== null) return res();
    child.on('exit', () => res());
    child.kill('SIGTERM');
    setTimeout(() => child.kill('SIGKILL'), 5000);
  });
}

// The server's config: one synthetic 640×480 stream paced at 25 fps,
// looping, its scene targets tracked, previews at `previewFps`. A target
// the checks add stays until they remove it (never lost by coasting nor
// merged into another, and a camera that shakes but does not pan never
// carries it out of the frame), however slow the machine between two steps.
// `streamYaml` replaces the synthetic stream (indented as a list item's
// keys, after "id"); `metrics` serves /metrics on a free port (logged).
// `ddsConfig`: a Cyclone DDS profile other than the process's CYCLONEDDS_URI.
export function serverConfig({ stream, domain, detector = 'ncc', targets = 2, previewFps = 10,
                               streamYaml = null, metrics = false, ddsConfig = null }) {
  const source = streamYaml ?? `    uri: synthetic
    realtime: true
    loop: true
    fps: 25
    synthetic:
      width: 640
      height: 480
      targets: ${targets}
      pan_px: 0
      frames: 100000
      track_targets: true
`;
  return `server:
  log_interval_s: 0
  exit_when_done: false
metrics:
  enabled: ${metrics}
  port: 0
dds:
  domain: ${domain}${ddsConfig ? `\n  config: ${ddsConfig}` : ''}
  preview:
    fps: ${previewFps}
    max_width: 640
    max_height: 480
detector:
  kind: ${detector}
tracker:
  lost_after: 1000000000
  merge_after: 0
streams:
  - id: ${stream}
${source}`;
}

export async function startStack(opts = {}) {
  const domain = opts.domain ?? 100 + (process.pid % 100);
  const stream = opts.stream ?? `web-${process.pid}`;
  const dir = mkdtempSync(join(tmpdir(), 'motiontrack-web-'));
  const cfg = join(dir, 'server.yaml');
  writeFileSync(cfg, serverConfig({ stream, domain, ...opts }));
  const server = start(join(build, 'server/motiontrack-server'), ['--config', cfg], 'motiontrack-server');
  await server.waitFor(/starting 1 streams/);
  const metricsPort = opts.metrics ? Number((await server.waitFor(/metrics: http:\/\/127\.0\.0\.1:(\d+)\//))[1]) : 0;
  const gwArgs = ['--port', '0', '--domain', String(domain), ...(opts.gatewayArgs || [])];
  const gateway = start(join(build, 'web/motiontrack-web'), gwArgs, 'motiontrack-web');
  const m = await gateway.waitFor(/listening on http:\/\/127\.0\.0\.1:(\d+)\//);
  return { domain, stream, dir, server, gateway, metricsPort, url: `http://127.0.0.1:${m[1]}/`, port: Number(m[1]) };
}

// The stack's server stopped and started again on its own config: its
// streams come back numbered from frame 0.
export async function restartServer(stack) {
  await stop(stack.server);
  stack.server = start(join(build, 'server/motiontrack-server'), ['--config', join(stack.dir, 'server.yaml')],
                       'motiontrack-server');
  await stack.server.waitFor(/starting 1 streams/);
}

export async function stopStack(stack) {
  if (!stack) return;
  await stop(stack.gateway);
  await stop(stack.server);
  removeQuietly(stack.dir);
}

// A run leaves nothing in /tmp. Never an error: a browser may still be
// writing into its profile as it goes (a lab's runs on another host), and
// then what it left stays for the system's cleaner.
function removeQuietly(path) {
  try {
    rmSync(path, { recursive: true, force: true, maxRetries: 5, retryDelay: 100 });
  } catch {
    // left behind, see above
  }
}

// `executablePath`: another way to start chromium (the lab's wrapper that
// runs it on a host of the lab). `under`: the folder for its profile (a lab
// stack's own, removed once the lab's hosts, the browser's too, are down).
export async function launchBrowser({ executablePath = chromiumPath, under = tmpdir() } = {}) {
  const { chromium } = await import(join(repo, 'web/node_modules/playwright-core/index.mjs'));
  const profile = mkdtempSync(join(under, 'motiontrack-chromium-'));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath,
    headless: true,
    viewport: { width: 1280, height: 900 },
    args: ['--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-component-update',
           '--disable-sync', '--no-first-run', '--disable-quic'],
  });
  // Removed once close() has seen the browser end (its 'close' event comes
  // while the browser may still write into the profile).
  const close = context.close.bind(context);
  context.close = async (...args) => {
    await close(...args);
    removeQuietly(profile);
  };
  return context;
}

// motiontrack-client watch STREAM --json -n count: the frames it printed.
// A lab stack runs it on the lab's host of the gateway (stack.onHost) with
// its DDS profile (stack.clientEnv).
export function watch(stack, count, timeoutS = 20, stream = stack.stream) {
  const client = [join(build, 'client/motiontrack-client'),
    '--domain', String(stack.domain), '--timeout', String(timeoutS), 'watch', stream, '--json', '-n', String(count)];
  const [cmd, ...args] = [...(stack.onHost || []), ...client];
  return new Promise((res, rej) => {
    execFile(cmd, args,
      { env: stack.clientEnv || env(), timeout: (timeoutS + 10) * 1000, maxBuffer: 64 << 20 },
      (err, stdout, stderr) => {
        if (err) return rej(new Error(`motiontrack-client watch: ${err.message}\n${stderr}`));
        res(stdout.trim().split('\n').filter(Boolean).map((l) => JSON.parse(l)));
      });
  });
}

// ---- a lab of hosts (scripts/netlab.sh): the tests across hosts ----

const netlab = join(repo, 'scripts/netlab.sh');
const network = join(repo, 'configs/cyclonedds-network.xml');

// Why a lab cannot be made here, or null when it can.
export function labMissing() {
  const why = missing();
  if (why) return why;
  if (process.getuid() !== 0) return 'a lab of network namespaces needs root';
  const r = spawnSync('bash', [netlab, 'check'], { encoding: 'utf8' });
  return r.status === 0 ? null : `network namespaces cannot be made here: ${r.stderr.trim()}`;
}

// Hosts 1 and 2: a server each, with one synthetic stream (streams[0],
// streams[1]); host 3: the gateway. Everything on the network profile and
// a domain of its own; the browser and the DDS client run on host 3 too
// (the gateway binds 127.0.0.1 there).
export async function startLabStack({ prefix = 'mtbrw', domain = 47 } = {}) {
  // The prefix and three of this process's id: two suites on one machine
  // never share a lab (scripts/netlab.sh names are at most 8 characters).
  const lab = prefix.slice(0, 5) + (process.pid % 46656).toString(36).padStart(3, '0');
  spawnSync('bash', [netlab, 'down', lab]); // what a killed run left
  const up = spawnSync('bash', [netlab, 'up', lab, '3'], { encoding: 'utf8' });
  if (up.status !== 0) throw new Error(`netlab up: ${up.stderr}`);
  const dir = mkdtempSync(join(tmpdir(), 'motiontrack-weblab-'));
  const clientEnv = { ...process.env, CYCLONEDDS_URI: `file://${network}` };
  const onHost = (i) => ['bash', netlab, 'exec', lab, String(i)]; // netlab.sh execs the program
  const stack = { lab, domain, dir, clientEnv, onHost: onHost(3), servers: [], streams: [] };
  try {
    for (const i of [1, 2]) {
      const stream = `lab-h${i}-${process.pid}`;
      const cfg = join(dir, `h${i}.yaml`);
      writeFileSync(cfg, serverConfig({ stream, domain, ddsConfig: network }));
      const server = start(onHost(i)[0], [...onHost(i).slice(1), join(build, 'server/motiontrack-server'),
        '--config', cfg], `motiontrack-server on host ${i}`, clientEnv);
      stack.servers.push(server);
      stack.streams.push(stream);
      await server.waitFor(/starting 1 streams/);
    }
    stack.gateway = start(onHost(3)[0], [...onHost(3).slice(1), join(build, 'web/motiontrack-web'),
      '--port', '0', '--domain', String(domain), '--dds-config', network], 'motiontrack-web on host 3', clientEnv);
    const m = await stack.gateway.waitFor(/listening on http:\/\/127\.0\.0\.1:(\d+)\//);
    stack.url = `http://127.0.0.1:${m[1]}/`;
    // Chromium on host 3: playwright talks to it over pipes, which a
    // network namespace does not cut.
    stack.chromium = join(dir, 'chromium-on-host-3');
    writeFileSync(stack.chromium, `#!/bin/sh\nexec ${onHost(3).map((a) => `'${a}'`).join(' ')} ${chromiumPath} "$@"\n`, { mode: 0o755 });
    return stack;
  } catch (e) {
    await stopLabStack(stack);
    throw e;
  }
}

export async function stopLabStack(stack) {
  if (!stack) return;
  await stop(stack.gateway);
  for (const s of stack.servers) await stop(s);
  spawnSync('bash', [netlab, 'down', stack.lab]); // and whatever still runs on its hosts
  removeQuietly(stack.dir);
}
