// The mouse drag of the end effector on a view: press on the handle, move, release; the server turns the
// target into a bounded spring force (nudgebot/viewer/drag.py). Exports window.NudgebotDrag.
(() => {
"use strict";

const { HANDLE_PX } = window.NudgebotViews;
const GRAB_SLACK_PX = 8;      // a press this far outside the handle still grabs it
const DRAG_RESEND_MS = 100;   // the server drops a drag not renewed within its lease (1 s)
const DRAG_MIN_GAP_MS = 30;   // at most ~30 drag requests a second

// Drag: press on the handle, move, release. The target keeps the depth coordinate the end effector
// had when it was grabbed (top view: its height; side view: its y), and the grab offset, so it
// does not jump to the cursor.
class DragController {
  constructor(view, getSnapshot, post) {
    this.view = view;
    this.getSnapshot = getSnapshot;
    this.post = post;
    this.active = null;
    this.hover = false;
    const c = view.canvas;
    c.addEventListener("pointerdown", (e) => this.down(e));
    c.addEventListener("pointermove", (e) => this.move(e));
    c.addEventListener("pointerup", (e) => this.up(e));
    c.addEventListener("pointercancel", (e) => this.up(e));
    c.addEventListener("lostpointercapture", (e) => this.up(e));
  }

  local(e) {
    const rect = this.view.canvas.getBoundingClientRect();
    return [e.clientX - rect.left, e.clientY - rect.top];
  }

  nearHandle(x, y) {
    const snap = this.getSnapshot();
    if (!snap) return false;
    const [hx, hy] = this.view.toCanvas(snap.ee_position);
    return Math.hypot(x - hx, y - hy) <= HANDLE_PX + GRAB_SLACK_PX;
  }

  down(e) {
    const [x, y] = this.local(e);
    if (!this.nearHandle(x, y)) return;
    const ee = this.getSnapshot().ee_position;
    const depth = ee[this.view.depth];
    const cursor = this.view.toWorld(x, y, depth);
    this.active = { id: e.pointerId, depth, offset: ee.map((v, i) => v - cursor[i]), target: ee.slice(), sent: 0 };
    this.view.canvas.setPointerCapture(e.pointerId);
    this.view.canvas.classList.add("dragging");
    this.timer = setInterval(() => this.send(true), DRAG_RESEND_MS);
    e.preventDefault();
  }

  move(e) {
    const [x, y] = this.local(e);
    if (!this.active) {
      this.hover = this.nearHandle(x, y);
      this.view.canvas.classList.toggle("grab", this.hover);
      return;
    }
    const cursor = this.view.toWorld(x, y, this.active.depth);
    this.active.target = cursor.map((v, i) => (i === this.view.depth ? this.active.depth : v + this.active.offset[i]));
    this.send(false);
  }

  send(renew) {
    const a = this.active;
    if (!a) return;
    const now = performance.now();
    if (!renew && now - a.sent < DRAG_MIN_GAP_MS) return;   // the resend timer delivers the latest target
    a.sent = now;
    this.post("/drag", { target: a.target.map((v) => Math.round(v * 1e4) / 1e4) });
  }

  up(e) {
    if (!this.active || (e.pointerId !== undefined && e.pointerId !== this.active.id)) return;
    clearInterval(this.timer);
    this.active = null;
    this.view.canvas.classList.remove("dragging");
    this.post("/release", {});
  }
}

window.NudgebotDrag = { DragController };
})();
