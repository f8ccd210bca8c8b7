// The overlay page in a real browser (Debian's chromium, headless, through
// playwright-core) against a real server and gateway on 127.0.0.1: the
// checks of overlay-checks.mjs (the page lists the stream, the video moves,
// boxes are drawn where the DDS tracks say, a box drawn with the mouse
// becomes a target that motiontrack-client sees, a box outside the frame
// shows the server's refusal, a target is removed with the keyboard), then
// the page's own: masks decoded, the grid view, a stream drawn again after
// its server restarted. A screenshot is kept in
// $MOTIONTRACK_ARTIFACTS (default build/test-artifacts).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { join } from 'node:path';
import { build, launchBrowser, missing, restartServer, startStack, stopStack, watch } from './harness.mjs';
import { overlayChecks } from './overlay-checks.mjs';

const why = missing();
const ctx = { artifacts: process.env.MOTIONTRACK_ARTIFACTS || join(build, 'test-artifacts') };
let stack, browser, page;

before(async () => {
  if (why) return;
  stack = await startStack();
  browser = await launchBrowser();
  page = await browser.newPage();
  page.on('pageerror', (e) => console.error('page error:', e.message));
  await page.goto(stack.url);
  Object.assign(ctx, { page, stream: stack.stream, watch: (n) => watch(stack, n) });
});

after(async () => {
  if (browser) await browser.close();
  await stopStack(stack);
});

const { stats } = overlayChecks(ctx, { skip: why || false });

test('masks are decoded from COCO RLE, column-major, zeros first (as the server encodes them)', { skip: why || false }, async () => {
  const alpha = await page.evaluate(async () => {
    const m = await import('/overlay.js');
    // 3 wide, 2 high: runs 1 off, 2 on, 3 off over (col 0: rows 0,1), (col 1: rows 0,1), ...
    const img = m.decodeMask({ width: 3, height: 2, counts: [1, 2, 3] }, [255, 0, 0]);
    return Array.from({ length: 6 }, (_, i) => img.data[i * 4 + 3]);
  });
  // On: column 0 row 1, column 1 row 0 (row-major indices 3 and 1).
  assert.deepEqual(alpha.map((a) => a > 0), [false, true, false, true, false, false]);
});

test('the grid view is one keystroke away and keeps drawing', { skip: why || false }, async () => {
  await page.locator('body').focus();
  await page.keyboard.press('g');
  assert.equal(await page.locator('#layout').getAttribute('aria-pressed'), 'true');
  assert.match(await page.locator('#view').getAttribute('class'), /grid/);
  const before = (await stats()).drawnSeq;
  await page.waitForFunction(([id, seq]) => window.motiontrack.stats()[id].drawnSeq > seq, [stack.stream, before],
    { timeout: 10000 });
  await page.keyboard.press('g');
  assert.equal(await page.locator('#layout').getAttribute('aria-pressed'), 'false');
});

test('a stream whose server restarted is drawn again, with its new frames\' tracks', { skip: why || false }, async () => {
  const shown = (await stats()).drawnSeq;
  assert.ok(shown > 100, `the stream has run long enough to tell its restart: frame ${shown}`);
  await restartServer(stack);
  // Numbered from 0 again: pictures far behind the last one are drawn, not
  // dropped as late, and with the tracks of the new numbering.
  await page.waitForFunction(([id, seq]) => {
    const s = window.motiontrack.stats()[id];
    return s.drawnSeq < seq && s.drawnTracksSeq === s.drawnSeq && s.drawnTracks.length > 0;
  }, [stack.stream, shown], { timeout: 90000 }); // a loaded machine restarts a server slowly
  const frames = await watch(stack, 5);
  assert.ok(frames.at(-1).frame < shown, `the server numbers from 0 again: ${frames.at(-1).frame} after ${shown}`);
});
