// evtr operator page (docs/operator-guide.md): reads the runtime's snapshots from /api/stream,
// draws them, and sends commands to /api/commands/<name>. Nothing here is the robot's state: every
// value shown comes from the latest snapshot. The token is kept for this tab only (sessionStorage).
"use strict";

const $ = (id) => document.getElementById(id);
const NEEDS_CONTROL = new Set(["teach_start", "repeat_start", "resume", "reset", "teleop", "set_param", "localise_at"]);
const SERIES_SECONDS = 60;

const page = {
  token: sessionStorage.getItem("evtr-token") || "",
  client: sessionStorage.getItem("evtr-client") || "",
  snap: null,          // the latest snapshot
  connected: false,
  you: false,          // this tab holds control
  routeMap: "",        // the map whose nodes are drawn on the route
  routeNodes: [],
  routeAt: 0,          // when they were loaded
  browseNodes: [],     // the map browser's map
  browseName: "",
  liveFrameUs: -1,
  teachNode: -1,
  series: [[], [], []],  // t (s), best offset (compressed columns), XTE (cm)
  plots: {},
};

// ---- identity and token -------------------------------------------------------------------------

if (!page.client) {
  const b = new Uint8Array(8);
  crypto.getRandomValues(b);
  page.client = "tab-" + Array.from(b, (x) => x.toString(16).padStart(2, "0")).join("");
  sessionStorage.setItem("evtr-client", page.client);
}
// `evtr serve` prints a URL with the token after '#': the fragment never leaves the browser.
if (location.hash.startsWith("#token=")) {
  page.token = decodeURIComponent(location.hash.slice(7));
  sessionStorage.setItem("evtr-token", page.token);
  history.replaceState(null, "", location.pathname);
}

function askToken(why) {
  $("token-dialog").hidden = false;
  if (why) $("token-dialog").querySelector("p").textContent = why;
  $("token-input").focus();
}
$("token-form").addEventListener("submit", (e) => {
  e.preventDefault();
  page.token = $("token-input").value.trim();
  sessionStorage.setItem("evtr-token", page.token);
  $("token-dialog").hidden = true;
  refreshMaps();
});

function headers(json) {
  const h = { "X-Evtr-Client": page.client };
  if (page.token) h["Authorization"] = "Bearer " + page.token;
  if (json) h["Content-Type"] = "application/json";
  return h;
}

async function getJson(path) {
  const r = await fetch(path, { headers: headers(false) });
  if (r.status === 401 || r.status === 403) askToken("The server refused the token: enter the one evtr serve printed.");
  if (!r.ok) throw new Error(path + ": " + r.status);
  return r.json();
}

// ---- commands -----------------------------------------------------------------------------------

async function send(name, body, quiet) {
  if (!page.token) {
    askToken();
    return false;
  }
  let r;
  try {
    r = await fetch("/api/commands/" + name, { method: "POST", headers: headers(true), body: JSON.stringify(body || {}) });
  } catch (e) {
    if (!quiet) showResult(name + ": " + e.message, true);
    return false;
  }
  let answer = {};
  try { answer = await r.json(); } catch (_) { /* an empty answer */ }
  if (r.status === 401 || r.status === 403) askToken("The server refused the token (" + r.status + "): enter the one evtr serve printed.");
  if (answer.notice) showNotice(answer.notice);
  if (!r.ok) {
    showResult(name + " refused (" + r.status + "): " + (answer.error || r.statusText), true);
    return false;
  }
  if (!quiet) showResult(name + ": accepted", false);
  return true;
}

function showResult(text, error) {
  const el = $("cmd-result");
  el.textContent = text;
  el.classList.toggle("err", !!error);
}
function showNotice(text) {
  const el = $("notice");
  el.textContent = text;
  el.hidden = !text;
}

function commandBody(name) {
  if (name === "teach_start") return { map: $("teach-map").value.trim(), teleop: $("teach-teleop").checked };
  if (name === "repeat_start")
    return { map: $("repeat-map").value, method: $("repeat-method").value, laps: Number($("repeat-laps").value),
             global_localisation: $("repeat-global").checked, start: startPrior() };
  return {};
}

function startPrior() {
  const v = $("repeat-start").value;
  return v === "near" ? "near:" + Math.max(0, Math.floor(Number($("repeat-near").value) || 0)) : v;
}
$("repeat-start").addEventListener("change", () => { $("repeat-near").hidden = $("repeat-start").value !== "near"; });

for (const b of document.querySelectorAll("button[data-cmd]"))
  b.addEventListener("click", () => send(b.dataset.cmd, commandBody(b.dataset.cmd)));
$("estop").addEventListener("click", () => send("estop", {}));
$("take").addEventListener("click", async () => {
  if (!(await send("take_control", {}))) {
    if (confirm("Another client holds control. Take it anyway?")) await send("take_control", { force: true });
  }
});
$("release").addEventListener("click", () => send("release_control", {}));
// Control is renewed once a second while this tab holds it (a silent holder may be replaced).
setInterval(() => { if (page.you && page.connected) send("take_control", {}, true); }, 1000);

// ---- teleop: the dead-man rule ------------------------------------------------------------------

const held = new Set();
const KEYS = { ArrowUp: "fwd", w: "fwd", W: "fwd", ArrowDown: "back", s: "back", S: "back",
               ArrowLeft: "left", a: "left", A: "left", ArrowRight: "right", d: "right", D: "right" };
let wasDriving = false;

function teleopCommand() {
  const v = Number($("tele-v").value) || 0, w = Number($("tele-w").value) || 0;
  return { v_mps: (held.has("fwd") ? v : 0) - (held.has("back") ? v : 0),
           w_radps: (held.has("left") ? w : 0) - (held.has("right") ? w : 0) };
}
function stopTeleop() {
  held.clear();
  for (const p of document.querySelectorAll(".pad")) p.classList.remove("held");
}
// About 10 messages a second while something is held; the runtime stops the robot 0.25 s after
// the last one, so a closed tab or a lost network stops it. Releasing sends one zero at once.
setInterval(() => {
  const canDrive = page.connected && page.you && page.snap && page.snap.allowed.includes("teleop");
  if (!canDrive) {
    if (held.size) stopTeleop();
    wasDriving = false;
    $("tele-state").textContent = page.snap && page.snap.teleop_active ? "teleop in force" : "";
    return;
  }
  if (held.size) {
    send("teleop", teleopCommand(), true);
    wasDriving = true;
  } else if (wasDriving) {
    send("teleop", { v_mps: 0, w_radps: 0 }, true);
    wasDriving = false;
  }
  $("tele-state").textContent = held.size ? "driving" : page.snap.teleop_active ? "teleop in force" : "";
}, 100);

function typing(e) { return e.target && (e.target.tagName === "INPUT" || e.target.tagName === "SELECT"); }
window.addEventListener("keydown", (e) => {
  if (typing(e) || !(e.key in KEYS)) return;
  held.add(KEYS[e.key]);
  e.preventDefault();
});
window.addEventListener("keyup", (e) => { if (e.key in KEYS) held.delete(KEYS[e.key]); });
window.addEventListener("blur", stopTeleop);
for (const p of document.querySelectorAll(".pad")) {
  const on = (e) => { e.preventDefault(); held.add(p.dataset.pad); p.classList.add("held"); };
  const off = () => { held.delete(p.dataset.pad); p.classList.remove("held"); };
  p.addEventListener("pointerdown", on);
  p.addEventListener("pointerup", off);
  p.addEventListener("pointerleave", off);
}

// ---- the stream ---------------------------------------------------------------------------------

function setConnected(ok, why) {
  page.connected = ok;
  $("conn").textContent = ok ? "live" : "no stream";
  $("conn").className = "conn " + (ok ? "ok" : "bad");
  $("banner").hidden = ok;
  if (!ok) {
    $("banner").textContent = "Stream lost" + (why ? " (" + why + ")" : "") + ": teleop stopped, reconnecting every second.";
    stopTeleop();
    updateControls();
  }
}

// Server-sent events read with fetch (EventSource cannot send the token).
async function stream() {
  for (;;) {
    try {
      const r = await fetch("/api/stream", { headers: headers(false) });
      if (r.status === 401 || r.status === 403) askToken("The server refused the token: enter the one evtr serve printed.");
      if (!r.ok || !r.body) throw new Error("HTTP " + r.status);
      const reader = r.body.getReader();
      const decoder = new TextDecoder();
      let buf = "";
      for (;;) {
        const { value, done } = await reader.read();
        if (done) throw new Error("the server closed it");
        buf += decoder.decode(value, { stream: true });
        let end;
        while ((end = buf.indexOf("\n\n")) >= 0) {
          const block = buf.slice(0, end);
          buf = buf.slice(end + 2);
          let event = "message", data = "";
          for (const line of block.split("\n")) {
            if (line.startsWith("event:")) event = line.slice(6).trim();
            else if (line.startsWith("data:")) data += line.slice(5).trim();
          }
          if (!data) continue;
          if (!page.connected) setConnected(true);
          const value = JSON.parse(data);
          if (event === "notice") showNotice(typeof value === "string" ? value : value.notice || data);
          else if (event === "control") onControl(value);
          else if (event === "status") onSnapshot(value);
        }
      }
    } catch (e) {
      setConnected(false, e.message);
    }
    await new Promise((res) => setTimeout(res, 1000));
  }
}

// ---- drawing ------------------------------------------------------------------------------------

const fmt = (x, d = 1) => (x === null || x === undefined || !isFinite(x) ? "–" : Number(x).toFixed(d));
const si = (x) => (x >= 1e6 ? fmt(x / 1e6, 2) + " M" : x >= 1e3 ? fmt(x / 1e3, 1) + " k" : fmt(x, 0) + " ");

function onSnapshot(s) {
  const prev = page.snap;
  page.snap = s;
  if (s.control) onControl(s.control);  // /api/status has it; the stream sends it as its own event
  if (s.notice) showNotice(s.notice);
  $("state").textContent = s.state;
  $("state").dataset.state = s.state;
  $("reason").textContent = s.reason;
  $("reason").title = s.reason;
  updateControls();
  updateFigures(s);
  updateFrames(s);
  if (s.match) updateCurves(s.match);
  updateSeries(s, prev);
  // The route of the map (again every 2 s while a teach adds nodes to it).
  if (s.map && (s.map !== page.routeMap || (s.nodes !== page.routeNodes.length && Date.now() - page.routeAt > 2000))) loadRoute(s.map);
  drawRoute($("route"), page.routeNodes, s);
  updateLog(s.log);
  if (!prev || prev.state !== s.state) refreshMaps();  // a teach that ended added a map
}

// Who holds control: {"holder": id or null, "silent": bool, "you": bool}.
function onControl(c) {
  page.you = !!c.you;
  $("control").textContent = c.you ? "control: this tab" : c.holder ? "control: " + c.holder + (c.silent ? " (silent)" : "") : "control: nobody";
  $("control").classList.toggle("you", !!c.you);
  updateControls();
}

function updateControls() {
  const s = page.snap;
  for (const b of document.querySelectorAll("button[data-cmd]")) {
    const name = b.dataset.cmd;
    b.disabled = !page.connected || !s || !s.allowed.includes(name) || (NEEDS_CONTROL.has(name) && !page.you);
  }
  for (const p of document.querySelectorAll(".pad")) p.disabled = !page.connected || !page.you || !s || !s.allowed.includes("teleop");
  $("take").disabled = !page.connected || page.you;
  $("release").disabled = !page.connected || !page.you;
  $("estop").disabled = false;  // always: if the stream is down the POST may still get through
}

function updateFigures(s) {
  const rows = [
    ["time", fmt(s.t_us / 1e6, 1) + " s (×" + fmt(s.realtime_factor, 2) + " real time)"],
    ["map", (s.map || "–") + (s.nodes ? " · " + s.nodes + " nodes" : "")],
    ["goal", s.goal >= 0 ? "node " + s.goal + (s.laps > 1 ? " · lap " + (s.laps_completed + 1) + " of " + s.laps : "") : "–"],
    ["events", si(s.event_rate_hz) + "ev/s"],
    ["frames", fmt(s.frame_rate_hz, 0) + " /s"],
    ["corrections", fmt(s.correction_rate_hz, 0) + " /s"],
    ["match latency", "p50 " + fmt(s.match_latency_p50_us, 0) + " µs · p99 " + fmt(s.match_latency_p99_us, 0) + " µs"],
    ["cross-track", s.xte_m === null || s.xte_m === undefined ? "– (simulator only)" : fmt(100 * s.xte_m, 1) + " cm"],
    ["command", fmt(s.command.v_mps, 2) + " m/s · " + fmt(s.command.w_radps, 2) + " rad/s" + (s.teleop_active ? " (teleop)" : "")],
    ["camera", s.camera || "–"],
    ["base", s.base || "–"],
  ];
  for (const q of s.queues || [])
    rows.push(["queue " + q.name, q.depth + "/" + q.capacity + " · " + q.pushed + " in · " + q.dropped + " " + (q.policy === "newest-wins" ? "replaced" : "dropped")]);
  if (s.run) rows.push(["run", s.run]);
  const t = $("figures");
  t.replaceChildren(...rows.map(([k, v]) => {
    const tr = document.createElement("tr");
    tr.append(Object.assign(document.createElement("td"), { textContent: k }), Object.assign(document.createElement("td"), { textContent: v }));
    return tr;
  }));
}

let frameLoading = false;
function updateFrames(s) {
  if (s.frame_us && s.frame_us !== page.liveFrameUs && !frameLoading) {
    frameLoading = true;
    page.liveFrameUs = s.frame_us;
    loadImage($("live"), "/api/live/frame.png?t=" + s.frame_us).finally(() => { frameLoading = false; });
    $("frame-t").textContent = "t = " + fmt(s.frame_us / 1e6, 2) + " s";
  }
  updateLocalisation(s);
  if (s.localisation) return;  // the stored frames are the hypotheses'
  const best = s.match && s.match.correction ? s.match.correction.best_node : -1;
  if (s.map && best >= 0 && best !== page.teachNode) {
    page.teachNode = best;
    loadImage($("teach"), "/api/maps/" + encodeURIComponent(s.map) + "/nodes/" + best + "/frame.png");
    $("teach-cap").textContent = "matched teach node " + best;
  }
}

// Global localisation: how far it has crept, and the best hypotheses with their stored frames and
// a button that starts the repeat there (localise_at), beside the live frame.
function updateLocalisation(s) {
  const l = s.localisation;
  $("localisation").hidden = !l;
  if (!l) { page.hypKey = ""; return; }
  const frac = l.max_creep_m > 0 ? Math.min(1, l.crept_m / l.max_creep_m) : 0;
  $("loc-bar").style.width = (100 * frac).toFixed(1) + "%";
  $("loc-text").textContent = "localising (" + l.prior + " start, " + l.hypotheses + " hypotheses): " +
      (l.max_creep_m > 0 ? "crept " + fmt(l.crept_m, 2) + " of at most " + fmt(l.max_creep_m, 1) + " m · " : "") +
      l.frames + " frames · margin " + fmt(l.margin, 3) + " (needs " + fmt(l.margin_needed, 3) + ")";
  $("loc-refused").hidden = !l.refused;
  $("loc-refused").textContent = l.refused
      ? "Not localised: the hypotheses did not separate. Compare the live frame with each stored frame; start where the robot is, or abort."
      : "";
  const key = s.map + "|" + l.best.map((h) => h.node).join(",");
  const may = page.connected && page.you && s.allowed.includes("localise_at");
  // While creeping the hypotheses move on a node every 20 cm: their frames are fetched again at most once a second.
  if (key !== page.hypKey && (l.refused || !page.hypAt || Date.now() - page.hypAt > 1000)) {
    page.hypKey = key;
    page.hypAt = Date.now();
    $("hypotheses").replaceChildren(...l.best.map((h, i) => {
      const li = document.createElement("li");
      const img = Object.assign(document.createElement("img"), { alt: "stored frame of node " + h.node });
      loadImage(img, "/api/maps/" + encodeURIComponent(s.map) + "/nodes/" + h.node + "/frame.png");
      const cap = Object.assign(document.createElement("div"), { className: "hyp-cap" });
      const b = Object.assign(document.createElement("button"), { textContent: "Start at " + h.node });
      b.dataset.node = h.node;
      b.addEventListener("click", () => send("localise_at", { node: h.node }));
      li.append(img, cap, b);
      return li;
    }));
    if (l.best.length) {
      loadImage($("teach"), "/api/maps/" + encodeURIComponent(s.map) + "/nodes/" + l.best[0].node + "/frame.png");
      page.teachNode = -1;
    }
  }
  $("teach-cap").textContent = l.best.length ? "best hypothesis: node " + l.best[0].node : "no hypothesis yet";
  const items = $("hypotheses").children;
  for (let i = 0; i < items.length && i < l.best.length; i++) {
    items[i].querySelector(".hyp-cap").textContent = (i === 0 ? "best: " : "") + "node " + l.best[i].node + " · " + fmt(l.best[i].score, 3);
    items[i].querySelector("button").disabled = !may;
  }
}

// Images go through fetch so that the token goes with them.
async function loadImage(img, path) {
  try {
    const r = await fetch(path, { headers: headers(false) });
    if (!r.ok) return;
    const url = URL.createObjectURL(await r.blob());
    const old = img.src;
    img.src = url;
    if (old.startsWith("blob:")) URL.revokeObjectURL(old);
  } catch (_) { /* the stream banner says when the server is gone */ }
}

// Axis numbers that fit: 12.5k, 1.2M, 0.05.
const compact = (v) => (v === null ? "" : Math.abs(v) >= 1e6 ? (v / 1e6).toFixed(1) + "M" : Math.abs(v) >= 1e4 ? (v / 1e3).toFixed(0) + "k"
  : Math.abs(v) >= 1e3 ? (v / 1e3).toFixed(1) + "k" : Number(v.toPrecision(3)).toString());
const yAxis = (extra) => Object.assign({ stroke: "#8a94a3", grid: { stroke: "#2a313b" }, values: (u, vals) => vals.map(compact), size: 50 }, extra || {});

const PALETTE = ["#4fa3ff", "#3ccf7a", "#f0b429", "#ff7ab6", "#a78bfa", "#2dd4bf", "#fb923c", "#e4e8ee", "#94a3b8"];

function plotWidth(id) { return Math.max(200, $(id).clientWidth - 4); }

function updateCurves(m) {
  const curves = m.curves || {};
  const n = curves.candidates || 0;
  if (!n) return;
  const half = curves.half;
  const xs = Array.from({ length: 2 * half + 1 }, (_, i) => i - half);
  const data = [xs, ...curves.values.slice(0, n)];
  const bestIdx = m.nodes.indexOf(m.correction.best_node);
  const peak = bestIdx >= 0 ? m.matches[bestIdx].offset_subpx : null;
  let p = page.plots.curves;
  if (!p || p.series.length !== n + 1 || p.nodes.join() !== m.nodes.join()) {
    if (p) p.destroy();
    const series = [{ label: "d" }, ...m.nodes.map((id, i) => ({ label: "node " + id, stroke: PALETTE[i % PALETTE.length], width: 1.5, points: { show: false } }))];
    p = new uPlot({
      width: plotWidth("curves"), height: 200, series, legend: { show: true },
      scales: { x: { time: false } },
      axes: [{ stroke: "#8a94a3", grid: { stroke: "#2a313b" }, label: "offset d (compressed columns)" }, yAxis()],
      hooks: { draw: [(u) => {
        if (u.peak === null || u.peak === undefined) return;
        const x = u.valToPos(u.peak, "x", true);
        u.ctx.save();
        u.ctx.strokeStyle = "#ff5b5b";
        u.ctx.setLineDash([4, 3]);
        u.ctx.beginPath();
        u.ctx.moveTo(x, u.bbox.top);
        u.ctx.lineTo(x, u.bbox.top + u.bbox.height);
        u.ctx.stroke();
        u.ctx.restore();
      }] },
    }, data, $("curves"));
    p.nodes = m.nodes.slice();
    page.plots.curves = p;
  }
  p.peak = peak;
  p.setData(data);

  const weights = m.weights || [];
  let w = page.plots.weights;
  const wdata = [m.nodes.slice(0, weights.length), weights];
  if (!w) {
    w = new uPlot({
      width: plotWidth("weights"), height: 200,
      series: [{ label: "node" }, { label: "weight", stroke: "#3ccf7a", fill: "rgba(60,207,122,.35)", paths: uPlot.paths.bars({ size: [0.7, 40] }), points: { show: false } }],
      scales: { x: { time: false }, y: { range: (u, min, max) => [0, max > 0 ? max * 1.05 : 1] } },
      axes: [{ stroke: "#8a94a3", grid: { stroke: "#2a313b" }, label: "node" }, yAxis()],
    }, wdata, $("weights"));
    page.plots.weights = w;
  } else w.setData(wdata);
}

function updateSeries(s, prev) {
  if (prev && s.t_us < prev.t_us) page.series = [[], [], []];  // a new run: its clock starts again
  const m = s.match;
  const bestIdx = m ? m.nodes.indexOf(m.correction.best_node) : -1;
  const t = s.t_us / 1e6;
  const [ts, off, xte] = page.series;
  if (ts.length && t <= ts[ts.length - 1]) return;
  ts.push(t);
  off.push(bestIdx >= 0 ? m.matches[bestIdx].offset_subpx : null);
  xte.push(s.xte_m === null || s.xte_m === undefined ? null : 100 * s.xte_m);
  while (ts.length && ts[0] < t - SERIES_SECONDS) { ts.shift(); off.shift(); xte.shift(); }
  let p = page.plots.series;
  if (!p) {
    p = new uPlot({
      width: plotWidth("series"), height: 200,
      series: [{ label: "t (s)" }, { label: "offset (columns)", stroke: "#4fa3ff", scale: "off" }, { label: "XTE (cm)", stroke: "#f0b429", scale: "cm" }],
      scales: { x: { time: false } },
      axes: [{ stroke: "#8a94a3", grid: { stroke: "#2a313b" } }, yAxis({ scale: "off", stroke: "#4fa3ff" }),
             yAxis({ scale: "cm", side: 1, stroke: "#f0b429", grid: { show: false } })],
    }, page.series, $("series"));
    page.plots.series = p;
  } else p.setData(page.series);
}

// The route of the map taught or repeated: its nodes (odometry of the teach), turning nodes
// marked, the goal ringed, and the robot's odometry pose.
async function loadRoute(name) {
  page.routeMap = name;
  page.routeAt = Date.now();
  try {
    page.routeNodes = await getJson("/api/maps/" + encodeURIComponent(name) + "/nodes");
    $("route-cap").textContent = name + " · " + page.routeNodes.length + " nodes";
  } catch (_) {
    page.routeNodes = [];  // a teach that has only just started has no nodes to show yet
  }
}

function fitTransform(canvas, points) {
  let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
  for (const [x, y] of points) { x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y); }
  if (!isFinite(x0)) { x0 = -1; x1 = 1; y0 = -1; y1 = 1; }
  const pad = 14, w = canvas.width - 2 * pad, h = canvas.height - 2 * pad;
  const k = Math.min(w / Math.max(x1 - x0, 0.5), h / Math.max(y1 - y0, 0.5));
  const cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
  return { k, px: (x) => canvas.width / 2 + (x - cx) * k, py: (y) => canvas.height / 2 - (y - cy) * k };
}

function drawRoute(canvas, nodes, s, selected) {
  const ctx = canvas.getContext("2d");
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  const pts = nodes.map((n) => [n.x_m, n.y_m]);
  if (s && s.odometry) pts.push([s.odometry.T_odom_base.x_m, s.odometry.T_odom_base.y_m]);
  const T = fitTransform(canvas, pts);
  canvas.transform = T;
  ctx.strokeStyle = "#3b4554";
  ctx.beginPath();
  nodes.forEach((n, i) => (i ? ctx.lineTo(T.px(n.x_m), T.py(n.y_m)) : ctx.moveTo(T.px(n.x_m), T.py(n.y_m))));
  ctx.stroke();
  for (const n of nodes) {
    ctx.fillStyle = n.kind === "turning" ? "#f0b429" : "#4fa3ff";
    ctx.beginPath();
    ctx.arc(T.px(n.x_m), T.py(n.y_m), n.kind === "turning" ? 3 : 2, 0, 2 * Math.PI);
    ctx.fill();
  }
  const ring = (n, color, r) => { ctx.strokeStyle = color; ctx.lineWidth = 2; ctx.beginPath(); ctx.arc(T.px(n.x_m), T.py(n.y_m), r, 0, 2 * Math.PI); ctx.stroke(); ctx.lineWidth = 1; };
  if (s && s.goal >= 0 && nodes[s.goal]) ring(nodes[s.goal], "#3ccf7a", 6);
  if (selected !== undefined && nodes[selected]) ring(nodes[selected], "#ff7ab6", 6);
  if (s && s.odometry) {
    const p = s.odometry.T_odom_base, x = T.px(p.x_m), y = T.py(p.y_m), a = -p.yaw_rad;
    ctx.fillStyle = "#ff5b5b";
    ctx.beginPath();
    ctx.moveTo(x + 9 * Math.cos(a), y + 9 * Math.sin(a));
    ctx.lineTo(x + 5 * Math.cos(a + 2.5), y + 5 * Math.sin(a + 2.5));
    ctx.lineTo(x + 5 * Math.cos(a - 2.5), y + 5 * Math.sin(a - 2.5));
    ctx.closePath();
    ctx.fill();
  }
}

function updateLog(lines) {
  const ol = $("log");
  const items = (lines || []).slice(-50).reverse().map((l) => {
    const li = document.createElement("li");
    li.className = l.level;
    li.textContent = fmt(l.t_us / 1e6, 1) + " s  " + l.level + "  " + l.message;
    return li;
  });
  if (ol.childElementCount !== items.length || (items[0] && ol.firstChild.textContent !== items[0].textContent)) ol.replaceChildren(...items);
}

// ---- the map browser ----------------------------------------------------------------------------

async function refreshMaps() {
  let maps;
  try { maps = await getJson("/api/maps"); } catch (_) { return; }
  const list = Array.isArray(maps) ? maps : maps.maps || [];
  const ul = $("maps");
  ul.replaceChildren(...list.map((m) => {
    const li = document.createElement("li");
    li.dataset.name = m.name;
    li.classList.toggle("sel", m.name === page.browseName);
    li.textContent = m.name + " · " + m.nodes + " nodes · " + fmt(m.length_m, 1) + " m" + (m.world ? " · " + m.world : "");
    if (m.error) li.append(Object.assign(document.createElement("span"), { className: "err", textContent: " (" + m.error + ")" }));
    li.addEventListener("click", () => browse(m.name));
    return li;
  }));
  const sel = $("repeat-map"), keep = sel.value;
  sel.replaceChildren(...list.filter((m) => !m.error).map((m) => Object.assign(document.createElement("option"), { value: m.name, textContent: m.name })));
  if (keep) sel.value = keep;
}

async function browse(name) {
  page.browseName = name;
  for (const li of $("maps").children) li.classList.toggle("sel", li.dataset.name === name);
  try { page.browseNodes = await getJson("/api/maps/" + encodeURIComponent(name) + "/nodes"); } catch (_) { page.browseNodes = []; }
  drawRoute($("map-route"), page.browseNodes, null);
  $("node-info").textContent = page.browseNodes.length + " nodes: click one";
}

$("map-route").addEventListener("click", (e) => {
  const c = $("map-route"), T = c.transform;
  if (!T || !page.browseNodes.length) return;
  const r = c.getBoundingClientRect();
  const x = (e.clientX - r.left) * (c.width / r.width), y = (e.clientY - r.top) * (c.height / r.height);
  let best = -1, bestD = Infinity;
  page.browseNodes.forEach((n, i) => {
    const d = Math.hypot(T.px(n.x_m) - x, T.py(n.y_m) - y);
    if (d < bestD) { bestD = d; best = i; }
  });
  if (best < 0 || bestD > 15) return;
  const n = page.browseNodes[best];
  drawRoute(c, page.browseNodes, null, best);
  loadImage($("node-frame"), "/api/maps/" + encodeURIComponent(page.browseName) + "/nodes/" + n.id + "/frame.png");
  $("node-info").textContent = "node " + n.id + (n.kind === "turning" ? " (turning)" : "") + " · x " + fmt(n.x_m, 2) + " m, y " +
    fmt(n.y_m, 2) + " m, yaw " + fmt((n.yaw_rad * 180) / Math.PI, 1) + "° · t " + fmt(n.t_us / 1e6, 2) + " s";
});

// ---- start --------------------------------------------------------------------------------------

if (!page.token) askToken();
updateControls();
refreshMaps();
stream();
