// The bt_nao dashboard page: one EventSource ("full" then "delta" events, see server.py), a map
// drawn from tiles of cell values in the palette the server sends, robots, curve, trees, chat.
"use strict";

const dash = {
  // read by the browser test and the benchmark
  latencies: [], serverLags: [], fulls: 0, deltas: 0, tilesDrawn: 0, chatLines: 0, treeUpdates: 0,
};
window.__dash = dash;
// the RGB pixels (row 0 = top) of tile "tx,ty" as drawn, for the browser test
dash.tilePixels = (key) => {
  const t = st.tiles.get(key);
  if (!t) return null;
  return Array.from(t.canvas.getContext("2d").getImageData(0, 0, st.side, st.side).data).filter((_, i) => i % 4 !== 3);
};
dash.tileKeys = () => [...st.tiles.keys()].sort();
dash.view = () => ({ ...view });
dash.robot = (name) => st.robots[name];

const st = {
  res: 0.01, side: 120, offset: 15, palette: {}, tiles: new Map(), robots: {}, paths: {},
  trees: {}, curve: [], curveLabel: "coverage", chat: [], now: 0, playback: null, bounds: null,
};
const view = { cx: 0, cy: 0, scale: 100, follow: "", auto: true }; // auto: fit as the map grows, until the user zooms or pans
const treeChoice = {}; // robot -> node id -> open, as the user left it (default: open while running)
const treeDirty = new Set();
let treeTimer = null;
const tileOrder = new Map(); // tile key -> arrival counter, so a late decode never overwrites a newer tile
let arrivals = 0;
let pendingLatency = []; // t_bus of events whose tiles are decoded but not yet on screen
let dirty = false;

const $ = (id) => document.getElementById(id);
const canvas = $("map");
const ctx = canvas.getContext("2d");

// ---- tiles ---------------------------------------------------------------------------------
async function inflate(b64) {
  const bytes = Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));
  const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("deflate"));
  return new Uint8Array(await new Response(stream).arrayBuffer());
}

function paletteRgb() {
  const lut = [];
  for (const [value, hex] of Object.entries(st.palette)) {
    lut[Number(value)] = [1, 3, 5].map((i) => parseInt(hex.slice(i, i + 2), 16));
  }
  return lut;
}

async function putTile(tile) {
  const key = tile.k.join(",");
  const order = ++arrivals;
  tileOrder.set(key, order);
  const cells = await inflate(tile.d);
  if (tileOrder.get(key) !== order) return; // a newer copy of this tile arrived meanwhile
  const n = st.side;
  const lut = paletteRgb();
  const image = new ImageData(n, n);
  for (let ix = 0; ix < n; ix++) {
    for (let iy = 0; iy < n; iy++) {
      const rgb = lut[cells[ix * n + iy]] || [255, 0, 255];
      const p = ((n - 1 - iy) * n + ix) * 4; // row 0 is the top (largest y)
      image.data[p] = rgb[0]; image.data[p + 1] = rgb[1]; image.data[p + 2] = rgb[2]; image.data[p + 3] = 255;
    }
  }
  let entry = st.tiles.get(key);
  if (!entry) {
    const c = document.createElement("canvas");
    c.width = n; c.height = n;
    entry = { canvas: c, tx: tile.k[0], ty: tile.k[1] };
    st.tiles.set(key, entry);
  }
  entry.canvas.getContext("2d").putImageData(image, 0, 0);
  dash.tilesDrawn++;
}

async function putTiles(tiles, tBus, tPush) {
  await Promise.all(tiles.map(putTile));
  if (tBus !== undefined) { pendingLatency.push(tBus); dash.serverLags.push(1000 * (tPush - tBus)); }
  if (view.auto && !view.follow) fit();
  redraw();
}

// ---- drawing -------------------------------------------------------------------------------
function mapBounds() {
  if (st.bounds) return st.bounds; // the known cells, from the server
  let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
  const size = st.side * st.res;
  for (const t of st.tiles.values()) {
    const x = (t.tx * st.side - st.offset) * st.res, y = (t.ty * st.side - st.offset) * st.res;
    x0 = Math.min(x0, x); y0 = Math.min(y0, y); x1 = Math.max(x1, x + size); y1 = Math.max(y1, y + size);
  }
  return x0 === Infinity ? null : [x0, y0, x1, y1];
}

function fit() {
  const b = mapBounds();
  if (!b) return;
  view.cx = (b[0] + b[2]) / 2; view.cy = (b[1] + b[3]) / 2;
  view.scale = Math.min(2000, Math.min(canvas.width / (b[2] - b[0]), canvas.height / (b[3] - b[1])) * 0.9);
  redraw();
}

const toScreen = (x, y) => [(x - view.cx) * view.scale + canvas.width / 2, (view.cy - y) * view.scale + canvas.height / 2];

function redraw() {
  if (dirty) return;
  dirty = true;
  requestAnimationFrame(draw);
}

function draw() {
  dirty = false;
  const r = canvas.getBoundingClientRect();
  if (r.width && (canvas.width !== Math.round(r.width) || canvas.height !== Math.round(r.height))) {
    canvas.width = Math.round(r.width); canvas.height = Math.round(r.height);
  }
  const f = view.follow && st.robots[view.follow];
  if (f && f.pose) { view.cx = f.pose[0]; view.cy = f.pose[1]; }
  ctx.fillStyle = st.palette[0] || "#808080";
  ctx.fillRect(0, 0, canvas.width, canvas.height);
  ctx.imageSmoothingEnabled = false;
  const size = st.side * st.res * view.scale;
  for (const t of st.tiles.values()) {
    const [sx, sy] = toScreen((t.tx * st.side - st.offset) * st.res, ((t.ty + 1) * st.side - st.offset) * st.res);
    ctx.drawImage(t.canvas, sx, sy, size, size);
  }
  const colours = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#e377c2", "#8c564b"];
  Object.keys(st.robots).sort().forEach((name, k) => {
    const colour = colours[k % colours.length];
    const path = st.paths[name] || [];
    ctx.strokeStyle = colour; ctx.lineWidth = 2; ctx.beginPath();
    path.forEach((p, i) => { const [x, y] = toScreen(p[0], p[1]); i ? ctx.lineTo(x, y) : ctx.moveTo(x, y); });
    ctx.stroke();
    const pose = st.robots[name].pose;
    if (!pose) return;
    const [x, y] = toScreen(pose[0], pose[1]);
    const radius = Math.max(4, Math.min(14, 0.15 * view.scale));
    ctx.fillStyle = colour; ctx.beginPath(); ctx.arc(x, y, radius, 0, 2 * Math.PI); ctx.fill();
    ctx.strokeStyle = "#fff"; ctx.beginPath(); ctx.moveTo(x, y);
    ctx.lineTo(x + 2 * radius * Math.cos(pose[2]), y - 2 * radius * Math.sin(pose[2])); ctx.stroke();
    ctx.fillStyle = "#000"; ctx.fillText(name, x + radius + 2, y - radius);
  });
  const drawn = Date.now();
  for (const tBus of pendingLatency) dash.latencies.push(drawn - tBus * 1000);
  pendingLatency = [];
}

// ---- pan and zoom --------------------------------------------------------------------------
function zoom(factor) { view.auto = false; view.scale = Math.max(5, Math.min(4000, view.scale * factor)); redraw(); }
$("zoom-in").onclick = () => zoom(1.5);
$("zoom-out").onclick = () => zoom(1 / 1.5);
$("fit").onclick = () => { $("follow").value = ""; view.follow = ""; view.auto = true; fit(); };
$("follow").onchange = (e) => { view.follow = e.target.value; redraw(); };
canvas.addEventListener("wheel", (e) => { e.preventDefault(); zoom(e.deltaY < 0 ? 1.2 : 1 / 1.2); }, { passive: false });
let drag = null;
canvas.addEventListener("mousedown", (e) => { drag = [e.clientX, e.clientY]; });
window.addEventListener("mouseup", () => { drag = null; });
window.addEventListener("mousemove", (e) => {
  if (!drag) return;
  view.cx -= (e.clientX - drag[0]) / view.scale; view.cy += (e.clientY - drag[1]) / view.scale;
  drag = [e.clientX, e.clientY]; view.follow = ""; view.auto = false; $("follow").value = ""; redraw();
});
window.addEventListener("resize", redraw);

// ---- robots, curve, chat -------------------------------------------------------------------
function showRobots() {
  const body = $("robots").tBodies[0];
  body.textContent = "";
  const follow = $("follow");
  for (const name of Object.keys(st.robots).sort()) {
    const r = st.robots[name];
    const row = body.insertRow();
    row.dataset.robot = name;
    if (r.lost) row.className = "lost";
    const p = r.pose;
    const state = (r.state || "silent") + (r.stopped ? " (stopped)" : "") + (r.lost ? " (lost)" : "");
    const battery = r.battery === null || r.battery === undefined ? "-" : `${Math.round(100 * r.battery)} %`;
    [name, state, p ? p[0].toFixed(2) : "-", p ? p[1].toFixed(2) : "-",
      p ? `${(p[2] * 180 / Math.PI).toFixed(0)}°` : "-", battery].forEach((v) => { row.insertCell().textContent = v; });
    if (![...follow.options].some((o) => o.value === name)) follow.add(new Option(name, name));
  }
}

function showCurve() {
  $("curve-label").textContent = st.curveLabel;
  const c = $("curve"), g = c.getContext("2d");
  g.fillStyle = "#15171a"; g.fillRect(0, 0, c.width, c.height);
  if (!st.curve.length) return;
  const tMax = Math.max(1, st.curve[st.curve.length - 1][0]);
  const vMax = st.curveLabel === "coverage" ? 1 : Math.max(1e-6, ...st.curve.map((p) => p[1]));
  g.strokeStyle = "#6fd66f"; g.lineWidth = 2; g.beginPath();
  st.curve.forEach((p, i) => {
    const x = 30 + (c.width - 40) * p[0] / tMax, y = c.height - 15 - (c.height - 25) * p[1] / vMax;
    i ? g.lineTo(x, y) : g.moveTo(x, y);
  });
  g.stroke();
  const last = st.curve[st.curve.length - 1];
  g.fillStyle = "#e6e6e6";
  g.fillText(st.curveLabel === "coverage" ? `${(100 * last[1]).toFixed(1)} % at ${last[0].toFixed(0)} s`
    : `${last[1].toFixed(2)} m² at ${last[0].toFixed(0)} s`, 34, 12);
}

function addChat(lines) {
  const logDiv = $("chat-log");
  for (const line of lines) {
    const div = document.createElement("div");
    div.className = `line from-${line.from}`;
    div.textContent = `${line.from} → ${line.to}: ${line.text}`;
    logDiv.appendChild(div);
    dash.chatLines++;
  }
  logDiv.scrollTop = logDiv.scrollHeight;
}

$("chat-form").onsubmit = async (e) => {
  e.preventDefault();
  const input = $("chat-input"), text = input.value.trim();
  if (!text) return;
  input.value = "";
  await fetch("chat", { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify({ text }) });
};

// ---- trees ---------------------------------------------------------------------------------
function treeBox(name) {
  let box = document.querySelector(`.tree[data-robot="${CSS.escape(name)}"]`);
  if (!box) {
    box = document.createElement("div");
    box.className = "tree"; box.dataset.robot = name;
    $("trees").appendChild(box);
  }
  return box;
}

function renderTree(name) {
  const tree = st.trees[name], box = treeBox(name);
  const choice = treeChoice[name] || (treeChoice[name] = {});
  const children = new Map();
  for (const n of Object.values(tree.nodes)) {
    if (!children.has(n.parent)) children.set(n.parent, []);
    children.get(n.parent).push(n);
  }
  const state = (st.robots[name] || {}).state;
  // the lifecycle state's subtree: its root is named after the state ("Survey" or "Survey.Survey")
  const isState = (n) => !!state && (n.name === state || n.name.startsWith(state + "."));
  const running = Object.values(tree.nodes).filter((n) => isState(n) && n.status === "RUNNING");
  const lifecycle = new Set((running.length ? running : Object.values(tree.nodes).filter(isState)).map((n) => n.id));
  const build = (node) => {
    const li = document.createElement("li");
    li.dataset.id = node.id;
    li.dataset.status = node.status;
    if (lifecycle.has(node.id)) li.classList.add("lifecycle");
    const label = `${node.name} (${node.type})${node.feedback ? "  " + node.feedback : ""}`;
    const kids = (children.get(node.id) || []).sort((a, b) => a.id - b.id);
    if (kids.length) {
      const details = document.createElement("details");
      details.open = node.id in choice ? choice[node.id] : node.status === "RUNNING" || node.parent < 0;
      const summary = document.createElement("summary");
      summary.onclick = () => { choice[node.id] = !details.open; };
      summary.textContent = label; summary.className = `st-${node.status}`;
      const ul = document.createElement("ul");
      kids.forEach((k) => ul.appendChild(build(k)));
      details.append(summary, ul); li.appendChild(details);
    } else {
      const span = document.createElement("span");
      span.textContent = label; span.className = `st-${node.status}`; li.appendChild(span);
    }
    return li;
  };
  const ul = document.createElement("ul");
  (children.get(-1) || []).forEach((r) => ul.appendChild(build(r)));
  const head = document.createElement("div");
  head.textContent = `${name}  tick ${tree.tick}`;
  const list = document.createElement("div");
  list.className = "running-list";
  list.textContent = `running: ${tree.running.join(" › ") || "none"}`;
  box.replaceChildren(head, ul, list);
  dash.treeUpdates++;
}

function mergeTrees(trees, whole) {
  for (const [name, t] of Object.entries(trees)) {
    if (whole || !st.trees[name]) st.trees[name] = { nodes: {}, tick: 0, running: [] };
    const tree = st.trees[name];
    for (const n of t.nodes) tree.nodes[n.id] = n;
    tree.tick = t.tick; tree.running = t.running;
    treeDirty.add(name);
  }
  // trees are redrawn at most every 200 ms: a whole DOM subtree costs more than a map tile
  if (!treeTimer) {
    treeTimer = setTimeout(() => { treeTimer = null; treeDirty.forEach(renderTree); treeDirty.clear(); }, whole ? 0 : 200);
  }
}

// ---- playback (replay only) ----------------------------------------------------------------
function showPlayback() {
  const p = st.playback;
  $("playback").hidden = !p;
  $("chat-input").disabled = !!p; // a replay only shows what was said
  $("chat-input").placeholder = p ? "a replay: the chat is read-only" : "status, help, start ...";
  if (!p) return;
  $("play-pause").textContent = p.paused ? "play" : "pause";
  const seek = $("seek");
  seek.max = p.duration;
  if (document.activeElement !== seek) seek.value = st.now;
  $("playback-time").textContent = `${st.now.toFixed(1)} / ${p.duration.toFixed(1)} s`;
}
const playback = (body) => fetch("playback", { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) });
$("play-pause").onclick = () => playback({ action: st.playback && st.playback.paused ? "play" : "pause" });
$("seek").onchange = (e) => playback({ action: "seek", t: Number(e.target.value) });

// ---- the event stream ----------------------------------------------------------------------
function apply(ev, whole) {
  if (ev.now !== undefined) { st.now = ev.now; $("clock").textContent = `t = ${st.now.toFixed(1)} s`; }
  if (ev.robots) { for (const [n, r] of Object.entries(ev.robots)) st.robots[n] = r; showRobots(); }
  if (ev.paths) {
    for (const [n, pts] of Object.entries(ev.paths)) st.paths[n] = whole ? pts : (st.paths[n] || []).concat(pts);
  }
  if (ev.curve) { st.curve = whole ? ev.curve : st.curve.concat(ev.curve); if (ev.curve_label) st.curveLabel = ev.curve_label; showCurve(); }
  if (ev.chat) addChat(ev.chat);
  if (ev.trees) mergeTrees(ev.trees, whole);
  if (ev.playback) { st.playback = ev.playback; showPlayback(); }
  if (ev.ended) { $("conn").textContent = "run over"; $("chat-input").disabled = true; }
  if (ev.bounds) st.bounds = ev.bounds;
  if (ev.tiles && ev.tiles.length) putTiles(ev.tiles, ev.t_bus, ev.t_push);
  redraw();
}

function onFull(e) {
  const s = JSON.parse(e.data);
  dash.fulls++;
  Object.assign(st, { res: s.resolution, side: s.tile_cells, offset: s.tile_offset, palette: s.palette,
    robots: {}, paths: {}, trees: {}, curve: [], playback: null, bounds: null });
  st.tiles.clear(); tileOrder.clear();
  $("chat-log").textContent = ""; $("trees").textContent = "";
  $("legend").innerHTML = ["X", "XO", "XH", "H", "O"].map((n, v) =>
    `<span class="swatch" style="background:${s.palette[v]}"></span>${n}`).join("");
  apply(s, true);
  showRobots(); showCurve(); showPlayback();
}

function connect() {
  const source = new EventSource("events");
  source.onopen = () => { $("conn").textContent = "live"; $("conn").className = "conn up"; };
  source.onerror = () => { $("conn").textContent = "reconnecting"; $("conn").className = "conn down"; };
  source.addEventListener("full", onFull);
  source.addEventListener("delta", (e) => { dash.deltas++; apply(JSON.parse(e.data), false); });
}
connect();
