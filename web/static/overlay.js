// Drawing a frame's tracks over its picture. Pure functions of the data
// the gateway sends (see net/track_json.h); coordinates arrive in source
// pixels and are scaled to the canvas here.

const PALETTE = [
  [255, 64, 64], [64, 200, 255], [255, 200, 0], [80, 255, 120],
  [255, 100, 255], [255, 150, 60], [150, 130, 255], [0, 255, 220],
];

// A track's colour, the same in every view (by id).
export function trackColor(id) {
  return PALETTE[((id % PALETTE.length) + PALETTE.length) % PALETTE.length];
}

const rgb = (c, a = 1) => `rgba(${c[0]}, ${c[1]}, ${c[2]}, ${a})`;

// COCO-style RLE (column-major counts of alternating 0 and 1 over a
// width × height grid, zeros first) into an RGBA image of the mask in `color`.
export function decodeMask(mask, color, alpha = 110) {
  const { width: w, height: h, counts } = mask;
  const img = new ImageData(w, h);
  let pos = 0;
  let on = false;
  for (const run of counts) {
    if (on) {
      for (let k = pos; k < pos + run && k < w * h; ++k) {
        const col = Math.floor(k / h);
        const row = k - col * h;
        const o = (row * w + col) * 4;
        img.data[o] = color[0];
        img.data[o + 1] = color[1];
        img.data[o + 2] = color[2];
        img.data[o + 3] = alpha;
      }
    }
    pos += run;
    on = !on;
  }
  return img;
}

// A box moved on by its velocity (px per frame interval) to `ahead`
// frame intervals after its frame.
export function extrapolated(box, velocity, ahead) {
  return [box[0] + velocity[0] * ahead, box[1] + velocity[1] * ahead, box[2], box[3]];
}

const maskCache = new WeakMap(); // track object → canvas of its decoded mask

function maskCanvas(track) {
  let c = maskCache.get(track);
  if (!c) {
    const img = decodeMask(track.mask, trackColor(track.id));
    c = new OffscreenCanvas(img.width, img.height);
    c.getContext('2d').putImageData(img, 0, 0);
    maskCache.set(track, c);
  }
  return c;
}

// Draws every track of `frame` (a "tracks" message) on ctx, scaled by
// `scale` (canvas px per source px). Returns the boxes drawn, in canvas
// pixels, for hit-testing and for the tests.
export function drawTracks(ctx, frame, scale, opts) {
  const drawn = [];
  if (!frame) return drawn;
  const lw = Math.max(2, Math.round(2 * Math.max(scale, 0.5)));
  ctx.save();
  ctx.font = `${Math.max(11, Math.round(13 * Math.max(scale, 0.7)))}px system-ui, sans-serif`;
  ctx.textBaseline = 'bottom';
  for (const t of frame.tracks) {
    const color = trackColor(t.id);
    const box = opts.ahead ? extrapolated(t.box, t.velocity, opts.ahead) : t.box;
    const [x, y, w, h] = box.map((v) => v * scale);
    if (opts.search) {
      const s = t.search_region.map((v) => v * scale);
      ctx.setLineDash([6, 4]);
      ctx.lineWidth = 1;
      ctx.strokeStyle = rgb(color, 0.6);
      ctx.strokeRect(s[0], s[1], s[2], s[3]);
      ctx.setLineDash([]);
    }
    if (opts.predicted) {
      const p = t.predicted.map((v) => v * scale);
      ctx.setLineDash([2, 3]);
      ctx.lineWidth = 1.5;
      ctx.strokeStyle = rgb(color, 0.9);
      ctx.strokeRect(p[0], p[1], p[2], p[3]);
      ctx.setLineDash([]);
    }
    if (opts.masks && t.mask && t.mask.width > 0 && t.mask.height > 0) {
      ctx.imageSmoothingEnabled = false;
      ctx.drawImage(maskCanvas(t), x, y, w, h);
    }
    const lost = t.state !== 'tracking';
    ctx.setLineDash(lost ? [8, 6] : []);
    ctx.lineWidth = lw;
    ctx.strokeStyle = rgb(color);
    ctx.strokeRect(Math.round(x), Math.round(y), Math.round(w), Math.round(h));
    ctx.setLineDash([]);
    if (opts.selected === t.id) {
      ctx.lineWidth = 1;
      ctx.strokeStyle = '#fff';
      ctx.strokeRect(Math.round(x) - lw - 1, Math.round(y) - lw - 1, Math.round(w) + 2 * lw + 2,
                     Math.round(h) + 2 * lw + 2);
    }
    if (opts.velocity) {
      const cx = x + w / 2, cy = y + h / 2;
      const k = 5 * scale; // the arrow shows five frame intervals of motion
      const ex = cx + t.velocity[0] * k, ey = cy + t.velocity[1] * k;
      if (Math.hypot(ex - cx, ey - cy) > 2) {
        ctx.lineWidth = 2;
        ctx.strokeStyle = rgb(color);
        ctx.beginPath();
        ctx.moveTo(cx, cy);
        ctx.lineTo(ex, ey);
        const a = Math.atan2(ey - cy, ex - cx);
        ctx.lineTo(ex - 7 * Math.cos(a - 0.4), ey - 7 * Math.sin(a - 0.4));
        ctx.moveTo(ex, ey);
        ctx.lineTo(ex - 7 * Math.cos(a + 0.4), ey - 7 * Math.sin(a + 0.4));
        ctx.stroke();
      }
    }
    // A track the object detector started carries its class (its label
    // too, unless renamed) and the score of its last confirming detection.
    const cls = t.class ? `${t.class !== t.label ? ' ' + t.class : ''} ${t.class_score.toFixed(2)}` : '';
    const text = `#${t.id}${t.label ? ' ' + t.label : ''}${cls} ${(t.confidence * 100).toFixed(0)}%` +
                 (lost ? ` ${t.state}` : '');
    const tw = ctx.measureText(text).width + 6;
    const ty = y > 18 ? y : y + h + 18;
    ctx.fillStyle = rgb([0, 0, 0], 0.6);
    ctx.fillRect(x, ty - 17, tw, 17);
    ctx.fillStyle = rgb(color);
    ctx.fillText(text, x + 3, ty - 2);
    drawn.push({ id: t.id, x, y, w, h, color });
  }
  ctx.restore();
  return drawn;
}
