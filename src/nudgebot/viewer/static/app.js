// The page: the state stream (/state, Server-Sent Events), the panels, the history, the backend selector.
// The 3D scene and its drag are in scene3d.js. Exports window.nudgebot (for scripts and tests).
import { CATEGORY_LOOK, Scene3D } from "/scene3d.js";

const $ = (id) => document.getElementById(id);
const PLOT_SECONDS = 20;
const MAX_HISTORY_ITEMS = 300;

const app = {
  state: null,          // the latest {snapshot, viewer}
  events: [],           // every event received, oldest first
  session: null,        // the session id the panels show
  goal: null,           // {attractor, action, corrected} of the running action
  lastReply: null,
  series: [],           // [t, confidence, gain, resample, correcting] for the rolling plot
  connected: false,
  instance: null,       // the server process the page talks to
};

const snapshot = () => (app.state ? app.state.snapshot : null);
const scene = new Scene3D($("scene"), $("labels"), post, snapshot);

// The server refuses a POST without the token it put in the page (other sites' pages cannot read it).
const TOKEN = document.querySelector('meta[name="nudgebot-token"]').content;

function post(path, body) {
  const headers = { "Content-Type": "application/json", "X-Nudgebot-Token": TOKEN };
  return fetch(path, { method: "POST", headers, body: JSON.stringify(body), keepalive: true })
    .then((r) => r.json())
    .then((reply) => { if (reply.error) showError(reply.error); return reply; })
    .catch(() => showError("the viewer server does not answer"));
}

function showError(message) {
  const el = $("error");
  el.textContent = message;
  el.hidden = !message;
}

// -- the stream ------------------------------------------------------------------------------------------
function connect() {
  const source = new EventSource("/state");
  source.onopen = () => setConnected(true);
  source.onerror = () => setConnected(false);   // EventSource reconnects by itself, with Last-Event-ID
  source.onmessage = (message) => {
    const data = JSON.parse(message.data);
    for (const event of data.events) onEvent(event);
    if (data.state) onState(data.state);
  };
}

function setConnected(on) {
  app.connected = on;
  const pill = $("conn");
  pill.textContent = on ? "live" : "reconnecting…";
  pill.className = "pill " + (on ? "ok" : "warn");
}

function onEvent(event) {
  app.events.push(event);
  if (event.session !== app.session && event.source !== "viewer") newSession(event.session);
  if (event.type === "action_started") {   // the DS path is drawn from where the hand was when the action began
    const snap = snapshot();
    app.goal = { attractor: event.attractor, action: event.action, corrected: false, start: snap ? snap.ee_position : null };
  }
  if (event.type === "correction_detected" && app.goal) app.goal.corrected = true;
  if (event.type === "action_completed" || event.type === "action_failed") app.goal = null;
  if (event.type === "viewer_error") showError(event.message);
  if (event.type === "planner_reply") app.lastReply = event;
  if (event.type === "planner_error") app.lastReply = { ...event, reply: "", prompt: app.lastReply ? app.lastReply.prompt : "" };
  addHistory(event);
  if (event.type === "planner_reply" || event.type === "planner_error") renderPlanner();
}

function newSession(id) {
  if (app.session !== null && id < app.session) return;   // a late event of the session just replaced
  app.session = id;
  app.goal = null;
  app.series = [];
  app.lastReply = null;
  renderPlanner();
}

function onState(state) {
  app.state = state;
  const snap = state.snapshot;
  const info = state.viewer;
  if (app.instance && info.instance !== app.instance) return location.reload();   // a new server process
  app.instance = info.instance;
  if (info.session !== app.session) newSession(info.session);
  const last = app.series[app.series.length - 1];
  if (!last || snap.t > last[0]) app.series.push([snap.t, snap.confidence, snap.gain_trans, snap.resample_rate, snap.correcting]);
  while (app.series.length && app.series[0][0] < snap.t - PLOT_SECONDS) app.series.shift();
  renderHeader(snap, info);
  renderAction(snap);
  renderMass(snap);
  renderNumbers(snap);
  drawPlot();
  scene.update(snap, app.goal);
}

// -- panels ------------------------------------------------------------------------------------------------
function renderHeader(snap, info) {
  $("scenario").textContent = info.scenario;
  $("memory").textContent = `memory: ${info.memory}`;
  $("simtime").textContent = `t = ${snap.t.toFixed(1)} s`;
  const select = $("backend");
  if (select.options.length !== info.backends.length) {
    select.innerHTML = info.backends.map((b) => `<option value="${b}">${b}</option>`).join("");
  }
  if (document.activeElement !== select) select.value = info.switching || info.backend;
  $("switching").hidden = !info.switching;
  $("switching").textContent = info.switching ? `starting ${info.switching}…` : "";
  if (info.error) showError(info.error);
}

function renderAction(snap) {
  $("action").textContent = snap.action || (snap.asking ? `asking: ${snap.asking.join(" or ")}? nudge the arm to choose`
    : (snap.thinking ? "— waiting for the planner —" : "— holding —"));
  const corrected = snap.action && snap.planned && snap.action !== snap.planned;
  $("planned").textContent = corrected ? `planned: ${snap.planned} → corrected by the person` : (snap.planned ? "as planned" : "");
  $("planned").className = corrected ? "sub corrected" : "sub";
  setChip("chip-thinking", snap.thinking);
  setChip("chip-correcting", snap.correcting);
  setChip("chip-drag", !!snap.drag, snap.drag ? `mouse: ${Math.hypot(...snap.drag.force).toFixed(1)} N` : "");
  setChip("chip-holding", !!snap.robot_holding, `holding: ${snap.robot_holding}`);
  setChip("chip-person", !!snap.human_approaching, `person → ${snap.human_approaching}`);
  $("corrections").textContent = String(snap.corrections);
}

function setChip(id, on, text) {
  const el = $(id);
  el.hidden = !on;
  if (text !== undefined && on) el.textContent = text;
}

function renderMass(snap) {
  const entries = Object.entries(snap.mass || {});
  const box = $("mass");
  if (!entries.length) {
    box.innerHTML = `<div class="empty">no action running: nothing to estimate</div>`;
    return;
  }
  const best = Math.max(...entries.map(([, m]) => m));
  box.innerHTML = entries.map(([name, m]) => {
    const obj = snap.objects[name];
    const look = CATEGORY_LOOK[obj ? obj.category : "A"] || CATEGORY_LOOK.A;
    const color = look.stroke;
    return `<div class="bar-row${m === best && m > 0 ? " best" : ""}"><span class="bar-name">${escapeHtml(name)}</span>` +
      `<span class="bar"><span style="width:${(100 * m).toFixed(1)}%;background:${color}"></span></span>` +
      `<span class="bar-value">${m.toFixed(2)}</span></div>`;
  }).join("");
}

function renderNumbers(snap) {
  $("n-conf").textContent = snap.confidence.toFixed(2);
  $("n-conf-parts").textContent = `${snap.confidence_trans.toFixed(2)} / ${snap.confidence_rot.toFixed(2)}`;
  $("n-gain").textContent = snap.gain_trans.toFixed(1);
  $("n-resample").textContent = snap.resample_rate.toFixed(2);
}

function drawPlot() {
  const canvas = $("plot");
  const rect = canvas.getBoundingClientRect();
  const ratio = window.devicePixelRatio || 1;
  if (canvas.width !== Math.round(rect.width * ratio)) {
    canvas.width = Math.round(rect.width * ratio);
    canvas.height = Math.round(rect.height * ratio);
  }
  const ctx = canvas.getContext("2d");
  ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
  const w = rect.width, h = rect.height, left = 30, bottom = 16, top = 6;
  ctx.clearRect(0, 0, w, h);
  const series = app.series;
  const tEnd = series.length ? series[series.length - 1][0] : 0;
  const tStart = Math.max(0, tEnd - PLOT_SECONDS);
  const span = Math.max(tEnd - tStart, PLOT_SECONDS);
  const X = (t) => left + ((t - tStart) / span) * (w - left - 8);
  const Y = (v) => top + (1 - v) * (h - top - bottom);
  ctx.fillStyle = "rgba(224,36,94,0.10)";   // correcting: shaded
  for (let i = 1; i < series.length; i++) {
    if (series[i][4]) ctx.fillRect(X(series[i - 1][0]), top, X(series[i][0]) - X(series[i - 1][0]) + 0.5, h - top - bottom);
  }
  ctx.strokeStyle = "#e3e6eb";
  ctx.fillStyle = "#7b8494";
  ctx.font = "10px system-ui, sans-serif";
  ctx.lineWidth = 1;
  ctx.textAlign = "right";
  for (const v of [0, 0.5, 1]) {
    ctx.beginPath(); ctx.moveTo(left, Y(v)); ctx.lineTo(w - 8, Y(v)); ctx.stroke();
    ctx.fillText(v.toFixed(1), left - 4, Y(v) + 3);
  }
  ctx.textAlign = "center";
  for (let t = Math.ceil(tStart / 5) * 5; t <= tEnd; t += 5) ctx.fillText(`${t} s`, X(t), h - 3);
  const curve = (index, scale, color) => {
    ctx.strokeStyle = color;
    ctx.lineWidth = 1.8;
    ctx.beginPath();
    series.forEach((s, i) => (i ? ctx.lineTo(X(s[0]), Y(s[index] / scale)) : ctx.moveTo(X(s[0]), Y(s[index] / scale))));
    ctx.stroke();
  };
  curve(3, 1, "#f0a020");
  curve(2, 85, "#159a9c");   // gain over its maximum (85 N·s/m, the paper's table)
  curve(1, 1, "#7a3fe0");
}

function renderPlanner() {
  const r = app.lastReply;
  $("prompt").textContent = r && r.prompt ? r.prompt : "—";
  if (!r) {
    $("reply").textContent = "—";
    $("reply-meta").textContent = "";
    return;
  }
  // a script that ran out has finished: nothing failed, so it is not shown as an error
  const failed = r.type === "planner_error" && !r.finished;
  $("reply").textContent = r.type !== "planner_error" ? r.reply : failed ? `(no valid reply) ${r.error || ""}` : r.error;
  $("reply").classList.toggle("failed", failed);
  $("reply-meta").textContent = r.type !== "planner_error" ? `→ ${r.action} · ${r.source} · ${r.latency_s.toFixed(2)} s` :
    failed ? "error" : "script finished";
}

// -- history -------------------------------------------------------------------------------------------------
function describe(e) {
  switch (e.type) {
    case "session_started": return `session started (${e.scenario}, ${e.backend} planner)`;
    case "session_ended": return "session ended";
    case "planner_query": return `planner asked (${e.valid} valid actions)`;
    case "planner_reply": return `planner: ${e.action} (${e.latency_s.toFixed(2)} s)`;
    case "reply_rejected": return `reply rejected: ${e.reason}`;
    case "planner_error": return e.finished ? e.error : `planner error: ${e.error}`;
    case "hold": return "robot holds still (no action from the planner)";
    case "action_started": return `started ${e.action}`;
    case "action_completed": return `completed ${e.action}`;
    case "action_failed": return `failed ${e.action}`;
    case "correction_started": return `correction may be starting (c = ${Number(e.confidence).toFixed(2)})`;
    case "correction_detected": return `CORRECTED ${e.from} → ${e.to}`;
    case "asking": return `ASKING: ${e.candidates.join(" or ")}? (${e.top} after ${e.wait_s} s)`;
    case "asking_answered": return `the person chose ${e.action}`;
    case "asking_timed_out": return `no nudge: ${e.action}`;
    case "correction_dismissed": return `push dismissed (${e.pushed_s} s)`;
    case "push_started": return `scripted push toward '${e.to}'${e.bump ? " (a bump)" : ""}`;
    case "push_ended": return `push ended (${e.peak_force_n} N peak)`;
    case "object_attached": return `picked up ${e.object}`;
    case "object_released": return `put down ${e.object} ${e.at}`;
    case "human_intent": return e.approaching ? `person reaches for ${e.approaching}` : "person's hand reaches for nothing";
    case "drag_started": return "mouse grabbed the hand";
    case "drag_ended": return "mouse let go";
    case "backend_switched": return `switched to the ${e.backend} planner`;
    case "viewer_error": return e.message;
    default: return e.type;
  }
}

function addHistory(event) {
  const list = $("history");
  const item = document.createElement("li");
  item.dataset.type = event.type;
  item.className = event.type.startsWith("correction") ? "correction " + event.type
    : event.type === "planner_error" && event.finished ? "script_finished" : event.type;
  if (event.type === "human_intent" || event.type === "planner_query") item.classList.add("minor");
  item.innerHTML = `<span class="t">${event.t.toFixed(2)}</span><span class="what"></span>`;
  item.lastChild.textContent = describe(event);
  list.prepend(item);
  while (list.children.length > MAX_HISTORY_ITEMS) list.lastChild.remove();
}

function escapeHtml(text) {
  return String(text).replace(/[&<>"]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" }[c]));
}

// -- controls, resizing, start ----------------------------------------------------------------------------------
$("error").addEventListener("click", () => showError(""));
$("backend").addEventListener("change", (e) => { showError(""); post("/backend", { backend: e.target.value }); });
$("restart").addEventListener("click", () => { showError(""); post("/backend", { backend: $("backend").value }); });
new ResizeObserver(() => {
  scene.resize();
  if (app.state) onState(app.state);
}).observe($("scene"));

// The arm's geometry comes from its MuJoCo model once (the stream then carries only the bodies' poses).
function loadModel() {
  fetch("/model").then((r) => (r.ok ? r.json() : Promise.reject(new Error(`/model: ${r.status}`))))
    .then((model) => { scene.setModel(model); app.model = model.arm; })
    .catch(() => setTimeout(loadModel, 1000));
}

// For scripts and tests: where things are on screen (viewport px), what WebGL drew, what the page has received.
window.nudgebot = {
  eeScreenPosition: () => (snapshot() ? scene.toClient(snapshot().ee_position) : null),
  worldToScreen: (p) => scene.toClient(p),
  scene: () => scene.info(),
  pixelAt: (p) => scene.pixelAt(p),
  model: () => app.model || null,
  state: () => app.state,
  events: () => app.events,
};

loadModel();
connect();
