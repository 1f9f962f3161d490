// The two orthographic views — top (x–y) and side (x–z) — of the arm, the kitchen and the belief
// (the mouse drag is in drag.js). Plain canvas, no libraries: the page must work offline.
// Exports window.NudgebotViews.
(() => {
"use strict";

const CATEGORY_LOOK = {
  A: { fill: "#f4a340", stroke: "#a8600f", name: "container (can be picked)" },
  B: { fill: "rgba(79,115,196,0.16)", stroke: "#4f73c4", name: "place" },
  C: { fill: "#72c05f", stroke: "#3d8a2d", name: "food" },
};
const COLORS = {
  grid: "#eceef2", gridMajor: "#d9dce3", axis: "#9aa1ad", text: "#39404d", muted: "#7b8494",
  arm: "#3b4556", joint: "#ffffff", handle: "#ff5a1f", particle: "rgba(128,72,230,0.30)",
  estimate: "#7a3fe0", goal: "#1f9d6b", goalOld: "#a4abb7", force: "#e0245e", person: "#d48400",
};
// Half-sizes (m) of the object markers, as in the MuJoCo kitchen.
const SIZE = { A: 0.06, B: 0.10, C: 0.03 };
const HANDLE_PX = 11;          // radius of the end-effector handle

class OrthoView {
  // axes: indices of the world axes drawn right and up; depth: the third one (fixed while dragging).
  constructor(canvas, title, axes, range) {
    this.canvas = canvas;
    this.title = title;
    this.axes = axes;
    this.depth = 3 - axes[0] - axes[1];
    this.range = range;             // [[uMin, uMax], [vMin, vMax]] m
    this.resize();
  }

  resize() {
    const rect = this.canvas.getBoundingClientRect();
    const ratio = window.devicePixelRatio || 1;
    this.width = rect.width;
    this.height = rect.height;
    this.canvas.width = Math.round(rect.width * ratio);
    this.canvas.height = Math.round(rect.height * ratio);
    this.ctx = this.canvas.getContext("2d");
    this.ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
    const [[u0, u1], [v0, v1]] = this.range;
    const pad = 28;                 // px for the axis labels
    this.scale = Math.min((this.width - 2 * pad) / (u1 - u0), (this.height - 2 * pad - 18) / (v1 - v0));
    this.cx = this.width / 2 - this.scale * (u0 + u1) / 2;
    this.cy = (this.height + 18) / 2 + this.scale * (v0 + v1) / 2;
  }

  // world (3,) m -> canvas px
  toCanvas(p) {
    return [this.cx + this.scale * p[this.axes[0]], this.cy - this.scale * p[this.axes[1]]];
  }

  // canvas px -> world (3,) m, the depth coordinate taken from `depthValue`
  toWorld(x, y, depthValue) {
    const p = [0, 0, 0];
    p[this.axes[0]] = (x - this.cx) / this.scale;
    p[this.axes[1]] = (this.cy - y) / this.scale;
    p[this.depth] = depthValue;
    return p;
  }

  // world -> viewport (client) px, for scripted pointer input
  toClient(p) {
    const rect = this.canvas.getBoundingClientRect();
    const [x, y] = this.toCanvas(p);
    return { x: rect.left + x, y: rect.top + y };
  }
}

function drawGrid(view) {
  const { ctx } = view;
  const [[u0, u1], [v0, v1]] = view.range;
  ctx.lineWidth = 1;
  for (let i = Math.ceil(u0 * 10); i <= Math.floor(u1 * 10); i++) line(view, i / 10, v0, i / 10, v1, i % 5 ? COLORS.grid : COLORS.gridMajor);
  for (let i = Math.ceil(v0 * 10); i <= Math.floor(v1 * 10); i++) line(view, u0, i / 10, u1, i / 10, i % 5 ? COLORS.grid : COLORS.gridMajor);
  ctx.fillStyle = COLORS.muted;
  ctx.font = "10px system-ui, sans-serif";
  const names = "xyz";
  ctx.textAlign = "center";
  for (let i = Math.ceil(u0 * 5); i <= Math.floor(u1 * 5); i++) {
    const [x, y] = view.toCanvas(uv(view, i / 5, v0));
    ctx.fillText((i / 5).toFixed(1), x, y + 13);
  }
  ctx.textAlign = "right";
  for (let i = Math.ceil(v0 * 5); i <= Math.floor(v1 * 5); i++) {
    const [x, y] = view.toCanvas(uv(view, u0, i / 5));
    ctx.fillText((i / 5).toFixed(1), x - 4, y + 3);
  }
  ctx.textAlign = "left";
  ctx.font = "600 12px system-ui, sans-serif";
  ctx.fillStyle = COLORS.text;
  ctx.fillText(view.title, 10, 16);
  ctx.font = "11px system-ui, sans-serif";
  ctx.fillStyle = COLORS.muted;
  const [xr, yr] = view.toCanvas(uv(view, u1, v0));
  ctx.textAlign = "right";
  ctx.fillText(`${names[view.axes[0]]} (m) →`, xr, yr + 25);
  const [xt, yt] = view.toCanvas(uv(view, u0, v1));
  ctx.textAlign = "left";
  ctx.fillText(`↑ ${names[view.axes[1]]} (m)`, xt + 4, yt - 6);
}

// a world point from view coordinates (u, v), depth 0
function uv(view, u, v) {
  const p = [0, 0, 0];
  p[view.axes[0]] = u;
  p[view.axes[1]] = v;
  return p;
}

function line(view, ua, va, ub, vb, color) {
  const { ctx } = view;
  const [xa, ya] = view.toCanvas(uv(view, ua, va));
  const [xb, yb] = view.toCanvas(uv(view, ub, vb));
  ctx.strokeStyle = color;
  ctx.beginPath();
  ctx.moveTo(xa, ya);
  ctx.lineTo(xb, yb);
  ctx.stroke();
}

// queue a label on the view's label layer (drawn after all shapes, so no marker hides a name)
function tag(view, text, x, y, color, align = "left", weight = "") {
  view.labels.push([text, x, y, color, align, weight]);
}

function label(ctx, text, x, y, color, align = "left", weight = "") {
  ctx.font = `${weight} 11px system-ui, sans-serif`;
  ctx.textAlign = align;
  ctx.lineWidth = 3;
  ctx.strokeStyle = "rgba(255,255,255,0.9)";
  ctx.strokeText(text, x, y);
  ctx.fillStyle = color;
  ctx.fillText(text, x, y);
}

// a label beside a marker of radius `r` px: to its right, or to its left where the right would be clipped
function sideLabel(view, text, x, y, r, color, weight = "") {
  const { ctx } = view;
  ctx.font = `${weight} 11px system-ui, sans-serif`;   // to measure the text
  const fits = x + r + 4 + ctx.measureText(text).width < view.width - 4;
  tag(view, text, fits ? x + r + 4 : x - r - 4, y, color, fits ? "left" : "right", weight);
}

function drawTable(view) {
  if (view.depth !== 1) return;     // side view: the table top at z = 0
  const { ctx } = view;
  const [[u0, u1], [v0]] = view.range;
  const [xa, ya] = view.toCanvas([u0, 0, 0]);
  const [xb, yb] = view.toCanvas([u1, 0, v0]);
  ctx.fillStyle = "#f1ede6";
  ctx.fillRect(xa, ya, xb - xa, yb - ya);
  line(view, u0, 0, u1, 0, "#c9bfae");
}

function drawObject(view, name, obj, held, approached) {
  const { ctx } = view;
  const look = CATEGORY_LOOK[obj.category] || CATEGORY_LOOK.A;
  const r = SIZE[obj.category] || 0.05;
  const p = obj.position;
  const [x, y] = view.toCanvas(p);
  const s = view.scale;
  ctx.fillStyle = look.fill;
  ctx.strokeStyle = look.stroke;
  ctx.lineWidth = held ? 2.5 : 1.2;
  ctx.beginPath();
  if (view.depth === 2) {           // top view: discs and squares
    if (obj.category === "B") ctx.rect(x - r * s, y - r * s, 2 * r * s, 2 * r * s);
    else ctx.arc(x, y, r * s, 0, 2 * Math.PI);
  } else {                          // side view: cylinders, slabs and balls as their silhouettes
    if (obj.category === "A") ctx.rect(x - r * s, y - 0.1 * s, 2 * r * s, 0.1 * s);
    else if (obj.category === "B") ctx.rect(x - r * s, y - 0.01 * s, 2 * r * s, 0.01 * s);
    else ctx.arc(x, y - r * s, r * s, 0, 2 * Math.PI);
  }
  ctx.fill();
  ctx.stroke();
  if (approached) {
    ctx.setLineDash([4, 3]);
    ctx.strokeStyle = COLORS.person;
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    ctx.arc(x, view.depth === 2 ? y : y - r * s, (r + 0.03) * s, 0, 2 * Math.PI);
    ctx.stroke();
    ctx.setLineDash([]);
  }
  // names only in the top view (in the side view everything on the table overlaps) and for the held item
  if (view.depth === 2 && obj.category === "B" && !held) {
    tag(view, name, x - r * s + 4, y - r * s + 13, look.stroke, "left", "600");   // a place: its name inside
  } else if (view.depth === 2 || held) {
    const text = held ? `${name} (held)` : name;
    sideLabel(view, text, x, y + 4, r * s, held ? COLORS.text : COLORS.muted, held ? "600" : "");
  }
  if (approached && view.depth === 2) tag(view, "person →", x - r * s - 4, y + 4, COLORS.person, "right", "600");
}

function drawCross(ctx, x, y, size, color, width) {
  ctx.strokeStyle = color;
  ctx.lineWidth = width;
  ctx.beginPath();
  ctx.moveTo(x - size, y); ctx.lineTo(x + size, y);
  ctx.moveTo(x, y - size); ctx.lineTo(x, y + size);
  ctx.stroke();
}

function drawBelief(view, snap, goal) {
  const { ctx } = view;
  ctx.fillStyle = COLORS.particle;
  for (const p of snap.particles || []) {
    const [x, y] = view.toCanvas(p);
    ctx.fillRect(x - 1.5, y - 1.5, 3, 3);
  }
  if (goal) {                       // the planner's attractor (grey once the person corrected it)
    const [x, y] = view.toCanvas(goal.attractor);
    const color = goal.corrected ? COLORS.goalOld : COLORS.goal;
    ctx.strokeStyle = color;
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.arc(x, y, 8, 0, 2 * Math.PI);
    ctx.stroke();
    drawCross(ctx, x, y, 12, color, 1);
    if (view.depth === 2) tag(view, goal.corrected ? "planned (corrected)" : "planned", x, y + 22, color, "center", "600");
  }
  if (snap.estimate) {
    const [x, y] = view.toCanvas(snap.estimate);
    ctx.fillStyle = COLORS.estimate;
    ctx.beginPath();
    ctx.moveTo(x, y - 7); ctx.lineTo(x + 7, y); ctx.lineTo(x, y + 7); ctx.lineTo(x - 7, y);
    ctx.closePath();
    ctx.fill();
    if (view.depth === 2) tag(view, "estimate", x - 9, y - 9, COLORS.estimate, "right", "600");
  }
}

function drawArm(view, snap) {
  const { ctx } = view;
  const points = [...(snap.link_positions || []), snap.ee_position].map((p) => view.toCanvas(p));
  const [bx, by] = points[0];
  ctx.fillStyle = COLORS.arm;
  if (view.depth === 2) {
    ctx.beginPath();
    ctx.arc(bx, by, 0.07 * view.scale, 0, 2 * Math.PI);
    ctx.fill();
  } else {
    ctx.fillRect(bx - 0.08 * view.scale, by - 0.03 * view.scale, 0.16 * view.scale, 0.03 * view.scale);
  }
  ctx.strokeStyle = COLORS.arm;
  ctx.lineWidth = 7;
  ctx.lineCap = "round";
  ctx.lineJoin = "round";
  ctx.beginPath();
  points.forEach(([x, y], i) => (i ? ctx.lineTo(x, y) : ctx.moveTo(x, y)));
  ctx.stroke();
  ctx.fillStyle = COLORS.joint;
  ctx.strokeStyle = COLORS.arm;
  ctx.lineWidth = 1.5;
  for (const [x, y] of points.slice(1, -1)) {
    ctx.beginPath();
    ctx.arc(x, y, 3, 0, 2 * Math.PI);
    ctx.fill();
    ctx.stroke();
  }
}

function drawForce(view, snap, drag) {
  const { ctx } = view;
  const [ex, ey] = view.toCanvas(snap.ee_position);
  if (drag) {                        // the cursor's spring: target and rubber band
    const [tx, ty] = view.toCanvas(drag.target);
    ctx.setLineDash([5, 4]);
    ctx.strokeStyle = COLORS.force;
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    ctx.moveTo(ex, ey); ctx.lineTo(tx, ty);
    ctx.stroke();
    ctx.setLineDash([]);
    ctx.fillStyle = COLORS.force;
    ctx.beginPath();
    ctx.arc(tx, ty, 4, 0, 2 * Math.PI);
    ctx.fill();
    const f = Math.hypot(...drag.force);
    tag(view, `${f.toFixed(1)} N`, tx + 8, ty - 6, COLORS.force, "left", "600");
  }
  const f = snap.human_force || [0, 0, 0];
  if (Math.hypot(f[view.axes[0]], f[view.axes[1]]) > 0.5) {   // 1 cm per N
    const tip = snap.ee_position.map((v, i) => v + 0.01 * f[i]);
    const [hx, hy] = view.toCanvas(tip);
    const angle = Math.atan2(hy - ey, hx - ex);
    ctx.strokeStyle = COLORS.force;
    ctx.fillStyle = COLORS.force;
    ctx.lineWidth = 3;
    ctx.beginPath();
    ctx.moveTo(ex, ey); ctx.lineTo(hx, hy);
    ctx.stroke();
    ctx.beginPath();
    ctx.moveTo(hx, hy);
    ctx.lineTo(hx - 9 * Math.cos(angle - 0.4), hy - 9 * Math.sin(angle - 0.4));
    ctx.lineTo(hx - 9 * Math.cos(angle + 0.4), hy - 9 * Math.sin(angle + 0.4));
    ctx.closePath();
    ctx.fill();
  }
}

function drawHandle(view, snap, active) {
  const { ctx } = view;
  const [x, y] = view.toCanvas(snap.ee_position);
  ctx.fillStyle = COLORS.handle;
  ctx.strokeStyle = "#ffffff";
  ctx.lineWidth = 3;
  ctx.beginPath();
  ctx.arc(x, y, active ? HANDLE_PX + 3 : HANDLE_PX, 0, 2 * Math.PI);
  ctx.fill();
  ctx.stroke();
  ctx.strokeStyle = COLORS.handle;
  ctx.lineWidth = 1.5;
  ctx.beginPath();
  ctx.arc(x, y, (active ? HANDLE_PX + 3 : HANDLE_PX) + 3, 0, 2 * Math.PI);
  ctx.stroke();
}

function drawView(view, snap, goal, hover) {
  const { ctx } = view;
  ctx.clearRect(0, 0, view.width, view.height);
  view.labels = [];
  drawGrid(view);
  if (!snap) return;
  drawTable(view);
  const held = snap.robot_holding;
  // the held object is drawn after the arm, so it stays visible under the hand
  for (const [name, obj] of Object.entries(snap.objects || {})) {
    if (name !== held) drawObject(view, name, obj, false, name === snap.human_approaching);
  }
  drawBelief(view, snap, goal);
  drawArm(view, snap);
  if (held && snap.objects[held]) drawObject(view, held, snap.objects[held], true, false);
  drawForce(view, snap, snap.drag);
  drawHandle(view, snap, hover || !!snap.drag);
  for (const args of view.labels) label(ctx, ...args);
}

window.NudgebotViews = { OrthoView, drawView, CATEGORY_LOOK, COLORS, HANDLE_PX };
})();
