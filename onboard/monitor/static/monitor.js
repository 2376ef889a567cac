// The monitor's page: polls /api/view and draws the map, the tiles and the
// formation error; the buttons post swarm commands after a confirmation.
// Plain JS, no libraries, nothing from the network.
"use strict";

const SVG = "http://www.w3.org/2000/svg";
const LIVE_POLL_MS = 250;
const COLOURS = { ok: "#3a9a5b", warn: "#e0a000", bad: "#d03030" };
let view = null;
let replay = null;          // {t0, t1, t} in a replay
let playing = false;
let pending = null;         // the command waiting for its confirmation

function el(tag, attrs, parent) {
  const node = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attrs || {})) node.setAttribute(k, v);
  if (parent) parent.appendChild(node);
  return node;
}

function fmt(value, digits, unit) {
  return value === null || value === undefined ? "–" : value.toFixed(digits) + (unit || "");
}

// ------------------------------------------------------------------ the map
function drawMap(v) {
  const svg = document.getElementById("map");
  svg.replaceChildren();
  const placed = v.boats.filter(b => b.x_m !== null);
  const pts = placed.map(b => [b.x_m, b.y_m]);
  if (v.fit) for (const p of v.fit.points) pts.push([p[1], p[2]]);
  if (!pts.length) {
    el("text", { x: 300, y: 300, "text-anchor": "middle", fill: "#667" }, svg).textContent =
      v.boats.length ? "no boat places yet (no estimates, no neighbours seen)" : "no boats heard yet";
    return;
  }
  const xs = pts.map(p => p[0]), ys = pts.map(p => p[1]);
  const cx = (Math.min(...xs) + Math.max(...xs)) / 2, cy = (Math.min(...ys) + Math.max(...ys)) / 2;
  const span = Math.max(Math.max(...xs) - Math.min(...xs), Math.max(...ys) - Math.min(...ys), 6) * 1.3;
  const scale = 600 / span;
  const X = x => 300 + (x - cx) * scale, Y = y => 300 - (y - cy) * scale;   // north up
  // a metre scale bar
  const bar = Math.pow(10, Math.floor(Math.log10(span / 4)));
  el("line", { x1: 20, y1: 580, x2: 20 + bar * scale, y2: 580, stroke: "#334", "stroke-width": 3 }, svg);
  el("text", { x: 20, y: 570, "font-size": 12 }, svg).textContent = `${bar} m`;
  const where = Object.fromEntries(placed.map(b => [b.id, b]));
  for (const [a, b] of v.links) {
    if (!where[a] || !where[b]) continue;
    el("line", { x1: X(where[a].x_m), y1: Y(where[a].y_m), x2: X(where[b].x_m), y2: Y(where[b].y_m),
      stroke: "#9aa6b8", "stroke-width": 1, class: "link" }, svg);
  }
  if (v.fit) {
    for (const [id, x, y] of v.fit.points) {
      el("circle", { cx: X(x), cy: Y(y), r: 9, fill: "none", stroke: "#5560a0", "stroke-dasharray": "3 2",
        class: "fit", "data-id": id }, svg);
      if (where[id]) el("line", { x1: X(x), y1: Y(y), x2: X(where[id].x_m), y2: Y(where[id].y_m),
        stroke: "#5560a0", "stroke-width": 0.7 }, svg);
    }
  }
  for (const b of placed) {
    const g = el("g", { class: "boat", "data-id": b.id, transform: `translate(${X(b.x_m)},${Y(b.y_m)})` }, svg);
    const h = b.heading_rad === null ? 0 : b.heading_rad * 180 / Math.PI;
    el("path", { d: "M 0 -13 L 8 9 L 0 4 L -8 9 Z", fill: COLOURS[b.level], stroke: "#223",
      transform: `rotate(${h})`, opacity: b.heading_rad === null ? 0.5 : 1 }, g);
    el("text", { x: 11, y: -9, "font-size": 13, "font-weight": "bold" }, g).textContent = b.id;
  }
}

// ------------------------------------------------------------------ the tiles
function drawTiles(v) {
  const tiles = document.getElementById("tiles");
  const seen = new Set();
  for (const b of v.boats) {
    seen.add(`tile-${b.id}`);
    let tile = document.getElementById(`tile-${b.id}`);
    if (!tile) {
      tile = document.createElement("div");
      tile.id = `tile-${b.id}`;
      tiles.appendChild(tile);
    }
    tile.className = `tile level-${b.level}`;
    tile.dataset.held = b.held;
    tile.dataset.throttle = b.throttle === null ? "" : b.throttle;
    tile.dataset.mode = b.mode;
    const batt = b.battery.remaining_pct !== null ? `${b.battery.remaining_pct}%`
      : b.battery.voltage_v !== null ? fmt(b.battery.voltage_v, 1, " V") : "–";
    const ack = lastAck(v, b.id);
    tile.innerHTML = `<h3>${b.name} <small>#${b.id}</small></h3>
      <div class="row"><span>${b.mode}${b.armed ? ", armed" : b.armed === false ? ", disarmed" : ""}</span>
        <span>${b.in_control ? "in control" : "not in control"}</span></div>
      <div class="row"><span>${b.mission}: ${b.phase || "–"}${b.detail && b.detail !== b.phase ? " (" + b.detail + ")" : ""}</span>
        <span>${b.held ? "HELD" : b.returning ? "RETURNING" : ""}</span></div>
      <div class="row"><span>throttle <b class="throttle">${fmt(b.throttle, 2)}</b></span><span>battery ${batt}</span></div>
      <div class="row"><span>error ${fmt(b.error_m, 2, " m")}</span><span>sees ${b.neighbours.join(",") || "–"}</span></div>
      <div class="row"><span>link ${b.link}</span><span>${fmt(b.age_s, 1, " s ago")}</span></div>
      <div class="trouble">${b.trouble.join("; ")}</div>
      <div class="ack">${ack}</div>`;
  }
  for (const tile of [...tiles.children]) if (!seen.has(tile.id)) tile.remove();
}

function lastAck(v, boat) {
  for (let i = v.commands.length - 1; i >= 0; i--) {
    const a = v.commands[i].acks[String(boat)];
    if (a) return `${v.commands[i].command}: ${a.result}${a.reason ? " (" + a.reason + ")" : ""}`;
  }
  return "";
}

// ------------------------------------------------------------------ the error over time
function drawChart(v) {
  const svg = document.getElementById("chart");
  svg.replaceChildren();
  document.getElementById("error-now").textContent = v.fit ? `${v.fit.error_m.toFixed(3)} m (${v.fit.shape})` : "–";
  document.getElementById("chart-time").textContent = `time: ${v.series_time}`;
  const s = v.series;
  if (s.length < 2) return;
  const t0 = s[0][0], t1 = s[s.length - 1][0], top = Math.max(...s.map(p => p[1]), 0.1);
  const X = t => 40 + (t - t0) / Math.max(t1 - t0, 1e-6) * 850, Y = e => 150 - e / top * 140;
  el("line", { x1: 40, y1: 150, x2: 890, y2: 150, stroke: "#99a" }, svg);
  el("text", { x: 2, y: 14, "font-size": 11 }, svg).textContent = `${top.toFixed(1)} m`;
  el("text", { x: 2, y: 150, "font-size": 11 }, svg).textContent = "0";
  el("text", { x: 890, y: 158, "font-size": 11, "text-anchor": "end" }, svg).textContent = `${t1.toFixed(0)} s`;
  el("polyline", { points: s.map(p => `${X(p[0]).toFixed(1)},${Y(p[1]).toFixed(1)}`).join(" "),
    fill: "none", stroke: "#2c5fa8", "stroke-width": 1.5, id: "error-line" }, svg);
  if (replay) el("line", { x1: X(replay.t), y1: 0, x2: X(replay.t), y2: 150, stroke: "#d03030" }, svg);
}

// ------------------------------------------------------------------ fetching
function render(v) {
  view = v;
  document.getElementById("source").textContent = v.source === "live" ? `live, fleet ${v.fleet}` : "replay";
  const times = v.boats.map(b => b.t_s).filter(t => t !== null);
  document.getElementById("clock").textContent = times.length ? `boat time ${Math.max(...times).toFixed(1)} s` : "";
  document.getElementById("controls").hidden = v.source !== "live";
  document.getElementById("replay-bar").hidden = v.source !== "replay";
  drawMap(v);
  drawTiles(v);
  drawChart(v);
  drawCommands(v);
}

function drawCommands(v) {
  const list = document.getElementById("commands");
  list.innerHTML = v.commands.slice().reverse().map(c => {
    const acks = Object.entries(c.acks).map(([b, a]) => `${b}:${a.result === "accepted" ? "✓" : "✗"}`).join(" ");
    return `<li data-id="${c.id}">${c.command}${c.shape ? " " + c.shape : ""} → ${JSON.stringify(c.to)}: ${acks || "no ack yet"}</li>`;
  }).join("");
}

async function fetchView(t) {
  const url = t === undefined ? "/api/view" : `/api/view?t=${t}`;
  try {
    const response = await fetch(url, { cache: "no-store" });
    const v = await response.json();
    if (v.replay) setupReplay(v.replay);
    render(v);
    document.getElementById("status").textContent = "";
  } catch (err) {
    document.getElementById("status").textContent = `monitor unreachable (${err})`;
  }
}

async function liveLoop() {
  await fetchView();
  if (!view || view.source === "live") setTimeout(liveLoop, LIVE_POLL_MS);
}

// ------------------------------------------------------------------ replay
function setupReplay(r) {
  const slider = document.getElementById("slider");
  if (!replay) {
    slider.min = r.t0; slider.max = r.t1; slider.value = r.t;
    slider.step = Math.max((r.t1 - r.t0) / 2000, 0.1);
  }
  replay = r;
  document.getElementById("replay-time").textContent = `${r.t.toFixed(1)} / ${r.t1.toFixed(1)} s`;
}

document.getElementById("slider").addEventListener("input", e => fetchView(Number(e.target.value)));
document.getElementById("play").addEventListener("click", () => {
  playing = !playing;
  document.getElementById("play").textContent = playing ? "❚❚" : "▶";
  if (playing) step();
});

async function step() {
  if (!playing || !replay) return;
  const slider = document.getElementById("slider");
  let t = Number(slider.value) + 1.0;
  if (t > replay.t1) { t = replay.t1; playing = false; document.getElementById("play").textContent = "▶"; }
  slider.value = t;
  await fetchView(t);
  if (playing) setTimeout(step, 100);
}

// ------------------------------------------------------------------ commands
function targets() {
  const text = document.getElementById("target").value.trim();
  if (text === "" || text === "all") return "all";
  return text.split(",").map(s => parseInt(s, 10)).filter(n => !Number.isNaN(n));
}

for (const button of document.querySelectorAll("#controls button[data-command]")) {
  button.addEventListener("click", () => {
    const body = { command: button.dataset.command, to: targets() };
    if (body.command === "change_shape") {
      body.shape = document.getElementById("shape-name").value.trim();
      body.gains_file = document.getElementById("gains-file").value.trim();
    }
    pending = body;
    const who = body.to === "all" ? `every boat of fleet ${view ? view.fleet : ""}` : `boats ${body.to.join(", ")}`;
    document.getElementById("confirm-text").textContent =
      `Send ${body.command.toUpperCase()}${body.shape ? " " + body.shape : ""} to ${who}?`;
    document.getElementById("confirm").hidden = false;
  });
}

document.getElementById("confirm-no").addEventListener("click", () => {
  pending = null;
  document.getElementById("confirm").hidden = true;
});

document.getElementById("confirm-yes").addEventListener("click", async () => {
  const body = pending;
  pending = null;
  document.getElementById("confirm").hidden = true;
  if (!body) return;
  const response = await fetch("/api/command", { method: "POST", headers: { "Content-Type": "application/json" },
    body: JSON.stringify(body) });
  const answer = await response.json();
  document.getElementById("status").textContent = response.ok ? `sent ${body.command} (${answer.id})` : answer.error;
});

liveLoop();
