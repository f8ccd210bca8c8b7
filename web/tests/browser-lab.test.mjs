// The overlay page across hosts: two servers on two
// hosts of a lab (scripts/netlab.sh), the gateway on a third, all on the
// network profile; chromium and the checking DDS client run on the
// gateway's host. The page lists both hosts' streams, and the checks of
// overlay-checks.mjs pass for each: its video, its boxes where DDS says,
// a drawn box added as a target on the server that has the stream, a
// refusal shown, a target removed. Needs root; skipped with the reason
// otherwise.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { join } from 'node:path';
import { build, labMissing, launchBrowser, startLabStack, stopLabStack, watch } from './harness.mjs';
import { overlayChecks } from './overlay-checks.mjs';

const why = labMissing();
const artifacts = process.env.MOTIONTRACK_ARTIFACTS || join(build, 'test-artifacts');
const hosts = [{ artifacts }, { artifacts }]; // the checks' context, one per server's host
let stack, browser, page;

before(async () => {
  if (why) return;
  stack = await startLabStack();
  browser = await launchBrowser({ executablePath: stack.chromium, under: stack.dir });
  page = await browser.newPage();
  page.on('pageerror', (e) => console.error('page error:', e.message));
  await page.goto(stack.url);
  stack.streams.forEach((stream, k) =>
    Object.assign(hosts[k], { page, stream, watch: (n) => watch(stack, n, 20, stream) }));
});

after(async () => {
  if (browser) await browser.close();
  await stopLabStack(stack);
});

test('the page lists the streams of both hosts', { skip: why || false }, async () => {
  for (const stream of stack.streams)
    await page.locator(`#streams button[data-stream="${stream}"]`).waitFor({ timeout: 30000 });
  const listed = await page.locator('#streams button[data-stream]').evaluateAll(
    (bs) => bs.map((b) => b.dataset.stream));
  assert.deepEqual([...listed].sort(), [...stack.streams].sort());
});

overlayChecks(hosts[0], { skip: why || false, label: 'stream of host 1' });
overlayChecks(hosts[1], { skip: why || false, label: 'stream of host 2' });
