// The MotionTrack live page: the gateway's WebSocket (/ws) brings each
// watched stream's preview pictures, every frame's tracks and the stream
// statuses; the JSON API (/api) adds and removes targets. Each picture is
// drawn with the tracks of its own frame (matched by sequence number), so
// the overlay never drifts from the video.

import { drawTracks, trackColor } from './overlay.js';

const $ = (id) => document.getElementById(id);
const TRACK_HISTORY = 120; // frames of tracks kept per stream, waiting for their picture
const LATENCY_WINDOW = 600;
// A frame number this far behind the last one seen is not a late message but
// a stream numbered from the start again (its server restarted, or a standby
// took over): the old numbering's tracks go, the new pictures are drawn.
const RESTART_GAP = 50;

const state = {
  streams: new Map(), // id → stream view state
  selected: null,     // stream id shown in single view and in the targets panel
  grid: false,
  selectedTrack: null,
  ws: null,
  tokenRequired: false,
};

const opts = () => ({
  masks: $('show-masks').checked,
  velocity: $('show-velocity').checked,
  predicted: $('show-predicted').checked,
  search: $('show-search').checked,
  extrapolate: $('extrapolate').checked,
});

function streamView(id) {
  let s = state.streams.get(id);
  if (!s) {
    s = {
      id, status: null, tracks: new Map(), latest: null, picture: null, pictureHeader: null,
      drawnSeq: -1, drawnTracks: [], drawnTimes: [], latencies: [], latencyParts: [], lastPictureAt: 0,
      tile: null,
      drawing: null,
    };
    state.streams.set(id, s);
  }
  return s;
}

// ---- the WebSocket ----

function connect() {
  const url = `${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}/ws`;
  const ws = new WebSocket(url);
  ws.binaryType = 'arraybuffer';
  state.ws = ws;
  ws.onopen = () => { setConnection('connected', 'ok'); subscribe(); };
  ws.onclose = () => {
    setConnection('disconnected — retrying', 'bad');
    setTimeout(connect, 1000);
  };
  ws.onmessage = (ev) => {
    if (typeof ev.data === 'string') onText(JSON.parse(ev.data));
    else onPicture(ev.data);
  };
}

function setConnection(text, kind) {
  const c = $('connection');
  c.textContent = text;
  c.className = `badge state-${kind === 'ok' ? 'live' : 'failed'}`;
}

// The streams on screen: only these pictures are sent (and encoded).
function subscribe() {
  if (!state.ws || state.ws.readyState !== WebSocket.OPEN) return;
  const ids = state.grid ? [...state.streams.keys()] : state.selected ? [state.selected] : [];
  state.ws.send(JSON.stringify({ subscribe: ids }));
}

function onText(msg) {
  if (msg.type === 'status') onStatus(msg.streams);
  else if (msg.type === 'tracks') onTracks(msg);
}

function onStatus(list) {
  let added = false;
  for (const st of list) {
    const s = streamView(st.id);
    added ||= !s.status;
    s.status = st;
  }
  if (!state.selected && list.length) {
    state.selected = list[0].id;
    added = true;
  }
  renderStreamList();
  if (added) { layout(); subscribe(); }
}

function onTracks(msg) {
  const s = streamView(msg.stream);
  msg.received_ms = Date.now();
  if (s.latest && s.latest.seq - msg.seq > RESTART_GAP) s.tracks.clear();
  s.tracks.set(msg.seq, msg);
  s.latest = msg;
  for (const seq of s.tracks.keys()) {
    if (s.tracks.size <= TRACK_HISTORY) break;
    s.tracks.delete(seq);
  }
  // The picture on screen was waiting for its own frame's tracks.
  if (s.pictureHeader && s.pictureHeader.seq === msg.seq && s.drawnTracksSeq !== msg.seq) draw(s);
  if (msg.stream === state.selected) renderTrackList(s);
}

async function onPicture(buf) {
  const n = new DataView(buf).getUint32(0, true);
  const header = JSON.parse(new TextDecoder().decode(new Uint8Array(buf, 4, n)));
  const s = streamView(header.stream);
  const bitmap = await createImageBitmap(new Blob([new Uint8Array(buf, 4 + n)], { type: 'image/jpeg' }));
  const behind = s.pictureHeader ? s.pictureHeader.seq - header.seq : 0;
  if (behind > 0 && behind <= RESTART_GAP) { bitmap.close(); return; } // out of order
  if (s.picture) s.picture.close();
  s.picture = bitmap;
  s.pictureHeader = header;
  draw(s);
  const now = Date.now();
  s.lastPictureAt = now;
  s.latencies.push(now - header.capture_ms);
  // Where the time went: capture → picture written (pipeline and JPEG
  // encoding), → gateway (DDS), → drawn (WebSocket, decoding, drawing).
  s.latencyParts.push([header.publish_ms - header.capture_ms, header.gateway_ms - header.publish_ms,
                       now - header.gateway_ms]);
  if (s.latencies.length > LATENCY_WINDOW) { s.latencies.shift(); s.latencyParts.shift(); }
  s.drawnTimes.push(now);
  while (s.drawnTimes.length && now - s.drawnTimes[0] > 2000) s.drawnTimes.shift();
}

// ---- drawing ----

function draw(s) {
  const tile = s.tile;
  if (!tile || !s.picture) return;
  const h = s.pictureHeader;
  const canvas = tile.canvas;
  if (canvas.width !== h.width || canvas.height !== h.height) {
    canvas.width = h.width;
    canvas.height = h.height;
  }
  const ctx = canvas.getContext('2d');
  ctx.drawImage(s.picture, 0, 0);
  tile.waiting.hidden = true;
  canvas.hidden = false;
  const o = opts();
  const frame = s.tracks.get(h.seq) || null;
  const scale = h.width / h.source_width;
  let ahead = 0;
  if (o.extrapolate && frame) {
    const fps = s.status && s.status.fps > 0 ? s.status.fps : 25;
    ahead = ((Date.now() - frame.capture_ms) / 1000) * fps;
  }
  s.drawnTracks = drawTracks(ctx, frame, scale, {
    ...o, ahead, selected: s.id === state.selected ? state.selectedTrack : null,
  });
  s.drawnSeq = h.seq;
  s.drawnTracksSeq = frame ? h.seq : -1;
  if (s.drawing) {
    const d = s.drawing;
    ctx.lineWidth = 1;
    ctx.setLineDash([4, 3]);
    ctx.strokeStyle = '#fff';
    ctx.strokeRect(Math.min(d.x0, d.x1), Math.min(d.y0, d.y1), Math.abs(d.x1 - d.x0), Math.abs(d.y1 - d.y0));
    ctx.setLineDash([]);
  }
}

// With extrapolation on, boxes move between pictures: redraw every frame.
function animate() {
  if ($('extrapolate').checked) for (const s of state.streams.values()) draw(s);
  requestAnimationFrame(animate);
}

// ---- layout and lists ----

function layout() {
  const view = $('view');
  view.classList.toggle('grid', state.grid);
  const shown = state.grid ? [...state.streams.keys()] : state.selected ? [state.selected] : [];
  for (const s of state.streams.values()) {
    if (!shown.includes(s.id) && s.tile) { s.tile.root.remove(); s.tile = null; }
  }
  for (const id of shown) {
    const s = streamView(id);
    if (!s.tile) s.tile = makeTile(s);
    s.tile.root.classList.toggle('selected', state.grid && id === state.selected);
    view.appendChild(s.tile.root);
    draw(s);
  }
}

function makeTile(s) {
  const root = document.createElement('div');
  root.className = 'tile';
  root.dataset.stream = s.id;
  const title = document.createElement('h3');
  const name = document.createElement('span');
  name.textContent = s.id;
  const stats = document.createElement('span');
  stats.className = 'stats';
  title.append(name, stats);
  const canvas = document.createElement('canvas');
  canvas.hidden = true;
  canvas.setAttribute('aria-label', `video of ${s.id}: drag a box to add a target, click a box to select it`);
  const waiting = document.createElement('div');
  waiting.className = 'waiting';
  waiting.textContent = 'waiting for pictures…';
  root.append(title, canvas, waiting);
  const tile = { root, canvas, stats, waiting };
  attachPointer(s, tile);
  title.addEventListener('click', () => selectStream(s.id));
  return tile;
}

function fmt(v, digits = 0) { return Number.isFinite(v) ? v.toFixed(digits) : '–'; }
function quantile(values, q) {
  if (!values.length) return NaN;
  const v = [...values].sort((a, b) => a - b);
  return v[Math.min(v.length - 1, Math.floor(q * v.length))];
}

function renderStreamList() {
  const ul = $('streams');
  const ids = [...state.streams.keys()].sort();
  // Rebuilt only when the set changes, so keyboard focus stays put.
  if (ul.dataset.ids !== ids.join('\n')) {
    ul.replaceChildren();
    for (const id of ids) {
      const li = document.createElement('li');
      const b = document.createElement('button');
      b.type = 'button';
      b.dataset.stream = id;
      b.addEventListener('click', () => selectStream(id));
      li.appendChild(b);
      ul.appendChild(li);
    }
    ul.dataset.ids = ids.join('\n');
  }
  for (const b of ul.querySelectorAll('button')) {
    const s = state.streams.get(b.dataset.stream);
    const st = s.status || {};
    const shownFps = s.drawnTimes.length / 2;
    b.classList.toggle('selected', s.id === state.selected);
    b.setAttribute('aria-current', s.id === state.selected ? 'true' : 'false');
    b.innerHTML = '';
    const name = document.createElement('strong');
    name.textContent = s.id;
    const badge = document.createElement('span');
    badge.className = `badge state-${(st.state || 'connecting').replace(/\s+/g, '-')}`;
    badge.textContent = st.state || '?';
    const stats = document.createElement('span');
    stats.className = 'stats';
    stats.textContent = `${st.width || '?'}×${st.height || '?'} · pipeline ${fmt(st.measured_fps, 1)} fps · ` +
      `${st.targets ?? 0} targets · dropped ${st.dropped ?? 0}` +
      (st.last_error ? ` · ${st.last_error}` : '');
    b.append(name, ' ', badge, stats);
    if (s.tile) {
      // A view that stopped is said so at a glance, with how long ago.
      const age = s.lastPictureAt ? (Date.now() - s.lastPictureAt) / 1000 : null;
      const stale = age !== null && age > 2;
      s.tile.stats.classList.toggle('stale', stale);
      s.tile.stats.textContent = stale
        ? `no picture for ${fmt(age, 0)} s (${st.state || 'unknown'})`
        : `view ${fmt(shownFps, 1)} fps · latency p50 ${fmt(quantile(s.latencies.slice(-100), 0.5))} ms`;
    }
  }
}

function renderTrackList(s) {
  $('targets-stream').textContent = s ? `of ${s.id}` : '';
  const ul = $('tracks');
  const frame = s && s.latest;
  const tracks = frame ? frame.tracks : [];
  const key = tracks.map((t) => `${t.id}:${t.state}`).join(',') + `|${state.selectedTrack}`;
  if (ul.dataset.key === key) return; // unchanged: keep focus
  ul.dataset.key = key;
  const focused = document.activeElement && document.activeElement.dataset.track;
  ul.replaceChildren();
  for (const t of tracks) {
    const li = document.createElement('li');
    const b = document.createElement('button');
    b.type = 'button';
    b.dataset.track = t.id;
    const c = trackColor(t.id);
    b.style.borderLeft = `6px solid rgb(${c.join(',')})`;
    b.textContent = `#${t.id}${t.label ? ' ' + t.label : ''} — ${t.state}`;
    b.classList.toggle('selected', t.id === state.selectedTrack);
    b.addEventListener('click', () => selectTrack(t.id));
    li.appendChild(b);
    ul.appendChild(li);
    if (String(t.id) === focused) b.focus();
  }
  if (!tracks.length) {
    const li = document.createElement('li');
    li.className = 'hint';
    li.textContent = 'no targets';
    ul.appendChild(li);
  }
}

function selectStream(id) {
  if (state.selected !== id) state.selectedTrack = null;
  state.selected = id;
  updateSelection();
  renderStreamList();
  renderTrackList(state.streams.get(id));
  layout();
  subscribe();
}

function selectTrack(id) {
  state.selectedTrack = id;
  updateSelection();
  const s = state.streams.get(state.selected);
  renderTrackList(s);
  if (s) draw(s);
  if (id !== null) $('remove').focus();
}

function updateSelection() {
  const has = state.selectedTrack !== null;
  $('selection').hidden = !has;
  if (has) $('selection-text').textContent = `Target #${state.selectedTrack} of ${state.selected} selected.`;
}

// ---- commands ----

function showReply(text, ok) {
  const r = $('reply');
  r.textContent = text;
  r.className = ok ? 'ok' : 'error';
}

function authHeaders() {
  const token = $('token').value || sessionStorage.getItem('motiontrack-token') || '';
  if (token) sessionStorage.setItem('motiontrack-token', token);
  return token ? { Authorization: `Bearer ${token}` } : {};
}

async function api(method, path, body) {
  const headers = { ...authHeaders() };
  if (body) headers['Content-Type'] = 'application/json';
  try {
    const res = await fetch(path, { method, headers, body: body ? JSON.stringify(body) : undefined });
    const j = await res.json().catch(() => ({ ok: false, error: `HTTP ${res.status}` }));
    return { status: res.status, ...j };
  } catch (e) {
    return { status: 0, ok: false, error: `gateway unreachable: ${e.message}` };
  }
}

async function addTarget(stream, box, label) {
  showReply(`Adding a target to ${stream}…`, true);
  const r = await api('POST', `/api/streams/${encodeURIComponent(stream)}/targets`,
                      { x: box[0], y: box[1], w: box[2], h: box[3], label });
  if (r.ok) showReply(`Added target #${r.track_id} to ${stream}.`, true);
  else showReply(`Refused (${r.status}): ${r.error}`, false);
  return r;
}

async function removeTarget(stream, id) {
  const r = await api('DELETE', `/api/streams/${encodeURIComponent(stream)}/targets/${id}`);
  if (r.ok) {
    showReply(`Removed target #${id} from ${stream}.`, true);
    selectTrack(null);
  } else {
    showReply(`Refused (${r.status}): ${r.error}`, false);
  }
  return r;
}

// ---- pointer: drag a box to add a target, click a box to select it ----

function attachPointer(s, tile) {
  const canvas = tile.canvas;
  const toCanvas = (ev) => {
    const r = canvas.getBoundingClientRect();
    return [(ev.clientX - r.left) * (canvas.width / r.width), (ev.clientY - r.top) * (canvas.height / r.height)];
  };
  canvas.addEventListener('pointerdown', (ev) => {
    if (ev.button !== 0) return;
    if (state.selected !== s.id) selectStream(s.id);
    canvas.setPointerCapture(ev.pointerId); // a box may end outside the picture
    const [x, y] = toCanvas(ev);
    s.drawing = { x0: x, y0: y, x1: x, y1: y };
  });
  canvas.addEventListener('pointermove', (ev) => {
    if (!s.drawing) return;
    [s.drawing.x1, s.drawing.y1] = toCanvas(ev);
    draw(s);
  });
  canvas.addEventListener('pointerup', (ev) => {
    const d = s.drawing;
    if (!d) return;
    s.drawing = null;
    [d.x1, d.y1] = toCanvas(ev);
    const scale = s.pictureHeader ? s.pictureHeader.width / s.pictureHeader.source_width : 1;
    const x = Math.min(d.x0, d.x1), y = Math.min(d.y0, d.y1);
    const w = Math.abs(d.x1 - d.x0), h = Math.abs(d.y1 - d.y0);
    if (w < 4 || h < 4) {
      // A click: select the track under it (the smallest box wins).
      const hits = s.drawnTracks.filter((b) => x >= b.x && x <= b.x + b.w && y >= b.y && y <= b.y + b.h);
      hits.sort((a, b) => a.w * a.h - b.w * b.h);
      selectTrack(hits.length ? hits[0].id : null);
      draw(s);
      return;
    }
    draw(s);
    addTarget(s.id, [x / scale, y / scale, w / scale, h / scale], '');
  });
}

// ---- keyboard ----

function onKey(ev) {
  if (ev.target.matches('input[type=text], input[type=number], input[type=password]')) return;
  const toggles = { m: 'show-masks', v: 'show-velocity', p: 'show-predicted', s: 'show-search', e: 'extrapolate' };
  if (toggles[ev.key]) {
    const box = $(toggles[ev.key]);
    box.checked = !box.checked;
    redrawAll();
  } else if (ev.key === 'g') {
    toggleGrid();
  } else if ((ev.key === 'Delete' || ev.key === 'Backspace') && state.selectedTrack !== null) {
    removeTarget(state.selected, state.selectedTrack);
  } else if (ev.key === 'Escape') {
    for (const s of state.streams.values()) s.drawing = null;
    selectTrack(null);
  } else {
    return;
  }
  ev.preventDefault();
}

function toggleGrid() {
  state.grid = !state.grid;
  $('layout').setAttribute('aria-pressed', String(state.grid));
  layout();
  subscribe();
}

function redrawAll() { for (const s of state.streams.values()) draw(s); }

async function init() {
  for (const id of ['show-masks', 'show-velocity', 'show-predicted', 'show-search', 'extrapolate'])
    $(id).addEventListener('change', redrawAll);
  $('layout').addEventListener('click', toggleGrid);
  $('remove').addEventListener('click', () => removeTarget(state.selected, state.selectedTrack));
  $('add-form').addEventListener('submit', (ev) => {
    ev.preventDefault();
    const f = new FormData(ev.target);
    if (!state.selected) { showReply('No stream selected.', false); return; }
    addTarget(state.selected, ['x', 'y', 'w', 'h'].map((k) => Number(f.get(k))), String(f.get('label') || ''));
  });
  document.addEventListener('keydown', onKey);
  const m = location.hash.match(/token=([^&]+)/);
  if (m) sessionStorage.setItem('motiontrack-token', decodeURIComponent(m[1]));
  $('token').value = sessionStorage.getItem('motiontrack-token') || '';
  const g = await fetch('/api/gateway').then((r) => r.json()).catch(() => ({}));
  state.tokenRequired = !!g.token_required;
  $('token-box').hidden = !state.tokenRequired;
  connect();
  setInterval(() => { renderStreamList(); }, 500);
  requestAnimationFrame(animate);
}

// For tests and benchmarks (read-only views of what the page drew).
window.motiontrack = {
  state,
  stats() {
    const out = {};
    for (const s of state.streams.values()) {
      out[s.id] = {
        drawnSeq: s.drawnSeq,
        drawnTracksSeq: s.drawnTracksSeq,
        drawnTracks: s.drawnTracks,
        latencies: [...s.latencies],
        latencyParts: s.latencyParts.map((p) => [...p]),
        pictureHeader: s.pictureHeader,
        state: s.status && s.status.state,
      };
    }
    return out;
  },
  trackColor,
};

init();
