// What the overlay page must do for one stream, as node:test tests: the
// stream is listed, its video moves, its boxes are drawn where the DDS
// tracks say, a box drawn with the mouse becomes a target that
// motiontrack-client sees, a box past the frame's edge is clipped to it and
// tracked, a target is removed with the keyboard.
//
// Run by browser.test.mjs (one server and gateway on 127.0.0.1) and by
// browser-lab.test.mjs (servers on two hosts of a lab, the gateway and the
// browser on a third, once per host's stream). `ctx` is filled in by the
// caller's before(): page, stream, watch(count) (frames of the stream as an
// independent DDS client prints them), artifacts (folder for a screenshot).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { mkdirSync } from 'node:fs';
import { join } from 'node:path';

export function overlayChecks(ctx, { skip = false, label = '' } = {}) {
  const named = (what) => (label ? `${what} (${label})` : what);
  const stats = () => ctx.page.evaluate((id) => window.motiontrack.stats()[id] || null, ctx.stream);

  // Waits until the page has drawn a picture and that picture's own tracks
  // (at least one, unless `tracks` is false: a check that adds its own
  // target needs only the picture, whatever the stream's targets became).
  async function waitForDrawn(min = 0, { tracks = true } = {}) {
    await ctx.page.waitForFunction(([id, min, tracks]) => {
      const s = window.motiontrack.stats()[id];
      return s && s.drawnSeq > min && s.drawnTracksSeq === s.drawnSeq &&
        (!tracks || s.drawnTracks.length > 0);
    }, [ctx.stream, min, tracks], { timeout: 30000 });
    return stats();
  }

  // Where a point of the frame (source pixels) is on the screen.
  async function screenPoint(x, y) {
    const box = await ctx.page.locator(`.tile[data-stream="${ctx.stream}"] canvas`).boundingBox();
    const s = await stats();
    const scale = s.pictureHeader.width / s.pictureHeader.source_width;
    const [cw, ch] = [s.pictureHeader.width, s.pictureHeader.height];
    return [box.x + (x * scale * box.width) / cw, box.y + (y * scale * box.height) / ch];
  }

  async function drag(from, to) {
    const a = await screenPoint(...from);
    const b = await screenPoint(...to);
    const mouse = ctx.page.mouse;
    await mouse.move(a[0], a[1]);
    await mouse.down();
    await mouse.move((a[0] + b[0]) / 2, (a[1] + b[1]) / 2, { steps: 4 });
    await mouse.move(b[0], b[1], { steps: 4 });
    await mouse.up();
  }

  test(named('the page lists the stream and shows it when chosen'), { skip }, async () => {
    const page = ctx.page;
    assert.equal(await page.title(), 'MotionTrack — live');
    const button = page.locator(`#streams button[data-stream="${ctx.stream}"]`);
    await button.waitFor({ timeout: 20000 });
    assert.match(await page.locator('#connection').textContent(), /connected/);
    await button.click();
    await page.locator(`.tile[data-stream="${ctx.stream}"] canvas`).waitFor({ timeout: 10000 });
  });

  test(named('the canvas shows moving video'), { skip }, async () => {
    await waitForDrawn();
    // The picture's number and a hash of its pixels, read together: on a
    // busy machine many pictures may come between two round trips.
    const sample = () => ctx.page.evaluate((id) => {
      const c = document.querySelector(`.tile[data-stream="${id}"] canvas`);
      const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
      let h = 0;
      for (let i = 0; i < d.length; i += 97) h = (h * 31 + d[i]) >>> 0;
      return { seq: window.motiontrack.stats()[id].drawnSeq, hash: h };
    }, ctx.stream);
    const a = await sample();
    await ctx.page.waitForFunction(([id, seq]) => window.motiontrack.stats()[id].drawnSeq > seq,
      [ctx.stream, a.seq], { timeout: 10000 });
    const b = await sample();
    assert.ok(b.seq > a.seq, `picture ${b.seq} after ${a.seq}`);
    assert.notEqual(a.hash, b.hash, `the canvas pixels did not change between pictures ${a.seq} and ${b.seq}`);
  });

  test(named('boxes are drawn where the DDS tracks say they are'), { skip }, async () => {
    const page = ctx.page;
    await waitForDrawn();
    // Snapshots of the canvas (kept in the page) for as long as an
    // independent DDS client records the stream's frames: on a busy machine
    // the client may take seconds to start. The last 30 are kept, more than
    // the record spans.
    await page.evaluate(() => { window.__snaps = []; });
    let watching = true;
    const recording = ctx.watch(90).finally(() => { watching = false; });
    const snapping = (async () => {
      while (watching) {
        await page.evaluate((id) => {
          const s = window.motiontrack.stats()[id];
          if (s.drawnTracksSeq !== s.drawnSeq) return;
          const c = document.querySelector(`.tile[data-stream="${id}"] canvas`);
          window.__snaps.push({
            seq: s.drawnSeq,
            drawn: s.drawnTracks.map((t) => ({ id: t.id, box: [t.x, t.y, t.w, t.h] })),
            scale: s.pictureHeader.width / s.pictureHeader.source_width,
            img: c.getContext('2d').getImageData(0, 0, c.width, c.height),
          });
          if (window.__snaps.length > 30) window.__snaps.shift();
        }, ctx.stream);
        await page.waitForTimeout(150);
      }
    })();
    const frames = await recording;
    await snapping;
    const bySeq = new Map(frames.map((f) => [f.frame, f]));
    // For each snapshot with the same frame in the DDS record: the fraction
    // of points on the left, right and bottom edges of each DDS box (the top
    // carries the label) where the track's colour is within 2 px — and, as
    // a control, the same for the box moved 40 px, which must not match.
    const result = await page.evaluate((dds) => {
      const out = [];
      for (const snap of window.__snaps) {
        const f = dds[snap.seq];
        if (!f) continue;
        const { data, width, height } = snap.img;
        const near = (x, y, c) => {
          for (let dy = -2; dy <= 2; ++dy) for (let dx = -2; dx <= 2; ++dx) {
            const px = Math.round(x) + dx, py = Math.round(y) + dy;
            if (px < 0 || py < 0 || px >= width || py >= height) continue;
            const o = (py * width + px) * 4;
            if (Math.abs(data[o] - c[0]) < 40 && Math.abs(data[o + 1] - c[1]) < 40 && Math.abs(data[o + 2] - c[2]) < 40) return true;
          }
          return false;
        };
        // Points of an edge inside another track's box (targets that cross)
        // or under its label (above the box, or below it near the top) may
        // be drawn over by it: not counted.
        const covered = (px, py, self) => f.tracks.some((o) => {
          if (o === self) return false;
          const [x, y, w, h] = o.box.map((v) => v * snap.scale);
          const inBox = px >= x - 3 && px <= x + w + 3 && py >= y - 3 && py <= y + h + 3;
          const labelTop = y > 18 ? y - 20 : y + h;
          const inLabel = px >= x - 3 && px <= x + Math.max(w, 160) && py >= labelTop && py <= labelTop + 20;
          return inBox || inLabel;
        });
        const fraction = (b, c, shift, self) => {
          const [x, y, w, h] = b.map((v) => v * snap.scale);
          const pts = [];
          for (let k = 0.1; k <= 0.9; k += 0.1) {
            pts.push([x + shift, y + k * h], [x + w + shift, y + k * h], [x + k * w + shift, y + h]);
          }
          const inside = pts.filter(([px, py]) => px >= 0 && py >= 0 && px < width && py < height &&
            !covered(px, py, self));
          return inside.length ? inside.filter(([px, py]) => near(px, py, c)).length / inside.length : null;
        };
        for (const t of f.tracks) {
          const c = window.motiontrack.trackColor(t.id);
          const drawn = snap.drawn.find((d) => d.id === t.id);
          out.push({
            seq: snap.seq, id: t.id, state: t.state, hit: fraction(t.box, c, 0, t), control: fraction(t.box, c, 40, t),
            dds: t.box.map((v) => v * snap.scale), drawn: drawn ? drawn.box : null,
          });
        }
      }
      return out;
    }, Object.fromEntries(bySeq));
    const checked = result.filter((r) => r.hit !== null);
    console.log(`# ${checked.length} track edges checked on ${new Set(checked.map((r) => r.seq)).size} pictures; e.g. ${JSON.stringify(checked.slice(0, 3))}`);
    assert.ok(checked.length >= 2, `too few snapshots matched a DDS frame: ${JSON.stringify(result)}`);
    for (const r of checked) {
      assert.ok(r.drawn && r.drawn.every((v, i) => Math.abs(v - r.dds[i]) < 0.5),
        `track ${r.id} of frame ${r.seq}: the page drew it at ${JSON.stringify(r.drawn)}, DDS says ${JSON.stringify(r.dds)}`);
      // A track not 'tracking' is drawn dashed: about half its edge.
      const least = r.state === 'tracking' ? 0.8 : 0.3;
      assert.ok(r.hit >= least, `track ${r.id} (${r.state}) of frame ${r.seq}: only ${r.hit} of its edge drawn in its colour`);
      if (r.control !== null) assert.ok(r.control < 0.5, `control matched too: ${JSON.stringify(r)}`);
    }
  });

  test(named('a box drawn on the canvas becomes a target that motiontrack-client sees'), { skip }, async () => {
    const page = ctx.page;
    await waitForDrawn(0, { tracks: false });
    await page.evaluate(() => { document.getElementById('reply').textContent = ''; });
    await drag([300, 200], [350, 250]);
    const reply = page.locator('#reply');
    await page.waitForFunction(() => /Added target #\d+/.test(document.getElementById('reply').textContent),
      null, { timeout: 15000 });
    const id = Number((await reply.textContent()).match(/#(\d+)/)[1]);
    const frames = await ctx.watch(15);
    assert.ok(frames.some((f) => f.tracks.some((t) => t.id === id)),
      `track ${id} is not in motiontrack-client watch: ${JSON.stringify(frames.at(-1))}`);
    assert.ok(frames.at(-1).tracks.find((t) => t.id === id), 'the new track is in the last frame');
    mkdirSync(ctx.artifacts, { recursive: true });
    await page.screenshot({ path: join(ctx.artifacts, `web-overlay${label ? `-${ctx.stream}` : ''}.png`) });
  });

  test(named('a box past the edge of the frame is clipped to it'), { skip }, async () => {
    const page = ctx.page;
    await waitForDrawn(0, { tracks: false });
    await page.evaluate(() => { document.getElementById('reply').textContent = ''; });
    await drag([600, 400], [700, 470]); // ends past the right edge of the 640-wide frame
    await page.waitForFunction(() => /Added target #\d+|Refused/.test(document.getElementById('reply').textContent),
      null, { timeout: 15000 });
    const text = await page.locator('#reply').textContent();
    assert.match(text, /Added target #\d+/, `the server clips a box that overlaps the frame: ${text}`);
    const id = Number(text.match(/#(\d+)/)[1]);
    const frames = await ctx.watch(15);
    assert.ok(frames.some((f) => f.tracks.some((t) => t.id === id)),
      `track ${id} is not in motiontrack-client watch: ${JSON.stringify(frames.at(-1))}`);
  });

  test(named('a target is selected and removed with the keyboard'), { skip }, async () => {
    const page = ctx.page;
    const s = await waitForDrawn();
    const id = s.drawnTracks[0].id;
    const button = page.locator(`#tracks button[data-track="${id}"]`);
    await button.focus();
    await page.keyboard.press('Enter');
    await page.locator('#selection').waitFor({ state: 'visible' });
    await page.keyboard.press('Delete');
    await page.waitForFunction((id) => document.getElementById('reply').textContent.includes(`Removed target #${id}`),
      id, { timeout: 15000 });
    const frames = await ctx.watch(10);
    assert.ok(!frames.at(-1).tracks.some((t) => t.id === id), `track ${id} is still published`);
  });

  return { stats };
}
