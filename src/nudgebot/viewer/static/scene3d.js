// The 3D scene: the arm from its own MuJoCo model (GET /model, poses in each snapshot), the kitchen's
// objects, the planned attractor and the path its DS takes, the belief (particles, estimate, mass per
// object), the person's force; orbit and zoom with the mouse, and drag the end effector to push the arm.
// three.js is vendored in /vendor (nothing is fetched from elsewhere).
import * as THREE from "three";
import { OrbitControls } from "/vendor/OrbitControls.js";

export const CATEGORY_LOOK = {
  A: { color: 0xd98c33, stroke: "#a8600f", name: "container (can be picked)" },
  B: { color: 0x5973bf, stroke: "#4f73c4", name: "place" },
  C: { color: 0x4dbf4d, stroke: "#3d8a2d", name: "food" },
};
const COLORS = { handle: 0xff5a1f, particle: 0x8048e6, estimate: 0x7a3fe0, goal: 0x1f9d6b, goalOld: 0xa4abb7,
                 force: 0xe0245e, person: 0xd48400, mass: 0x7a3fe0 };
const HANDLE_M = 0.035;          // radius of the end-effector handle
const GRAB_SLACK_PX = 24;        // a press this far from the handle's centre on screen still grabs it (it moves)
const DRAG_RESEND_MS = 100;      // the server drops a drag not renewed within its lease (1 s)
const DRAG_MIN_GAP_MS = 30;      // at most ~30 drag requests a second
const FORCE_M_PER_N = 0.01;      // the force arrow: 1 cm per N
const MASS_BAR_M = 0.3;          // a mass of 1 stands this tall above its object
const MAX_PARTICLES = 400;
const DS_MARK_S = 0.5;           // a mark on the DS path every 0.5 s of its motion
const MAX_POLAR_RAD = 1.3;       // the camera at least 15° above the horizon
const SOFTWARE_PIXEL_RATIO = 0.5;
const SOFTWARE_FRAME_MS = 200;   // in software GL at most 5 frames a second: it competes with the page for the CPU

// MuJoCo marks: z is up; quaternions are [w, x, y, z]
const quat = (q) => new THREE.Quaternion(q[1], q[2], q[3], q[0]);
const vec = (p) => new THREE.Vector3(p[0], p[1], p[2]);

function decode(b64, Type) {
  const bytes = Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));
  return new Type(bytes.buffer);
}

// A MuJoCo geom as a three.js mesh in its body's frame (three's cylinders and capsules run along y, MuJoCo's along z).
function geomMesh(geom, meshes) {
  const [a, b, c] = geom.size;
  let shape;
  switch (geom.type) {
    case "box": shape = new THREE.BoxGeometry(2 * a, 2 * b, 2 * c); break;
    case "sphere": shape = new THREE.SphereGeometry(a, 24, 16); break;
    case "ellipsoid": shape = new THREE.SphereGeometry(1, 24, 16).scale(a, b, c); break;
    case "capsule": shape = new THREE.CapsuleGeometry(a, 2 * b, 8, 24).rotateX(Math.PI / 2); break;
    case "cylinder": shape = new THREE.CylinderGeometry(a, a, 2 * b, 32).rotateX(Math.PI / 2); break;
    case "plane": shape = new THREE.PlaneGeometry(2 * a, 2 * b); break;
    case "mesh": {
      const m = meshes[geom.mesh];
      shape = new THREE.BufferGeometry();
      shape.setAttribute("position", new THREE.BufferAttribute(decode(m.vertices, Float32Array), 3));
      shape.setIndex(new THREE.BufferAttribute(decode(m.faces, Int32Array), 1));
      shape.computeVertexNormals();
      break;
    }
    default: return null;
  }
  const [r, g, bl, alpha] = geom.rgba;
  const material = geom.type === "plane"
    ? new THREE.MeshLambertMaterial({ color: 0xf1ede6 })
    : new THREE.MeshStandardMaterial({ color: new THREE.Color(r, g, bl), roughness: 0.55, metalness: 0.1,
                                       transparent: alpha < 1, opacity: alpha });
  const mesh = new THREE.Mesh(shape, material);
  mesh.position.copy(vec(geom.pos));
  mesh.quaternion.copy(quat(geom.quat));
  mesh.name = geom.name;
  return mesh;
}

function objectMesh(category) {
  const look = CATEGORY_LOOK[category] || CATEGORY_LOOK.A;
  let shape, lift;   // the kitchen's markers: a pot-sized cylinder, a flat place, a ball
  if (category === "B") { shape = new THREE.BoxGeometry(0.2, 0.2, 0.01); lift = 0.005; }
  else if (category === "C") { shape = new THREE.SphereGeometry(0.03, 20, 14); lift = 0.03; }
  else { shape = new THREE.CylinderGeometry(0.06, 0.06, 0.1, 32).rotateX(Math.PI / 2); lift = 0.05; }
  shape.translate(0, 0, lift);
  return new THREE.Mesh(shape, new THREE.MeshStandardMaterial({ color: look.color, roughness: 0.6,
    transparent: category === "B", opacity: category === "B" ? 0.85 : 1 }));
}

// Whether WebGL runs in software (SwiftShader, llvmpipe: no GPU), where multisampling costs the CPU more
// than the whole scene: then the edges stay jagged and the page stays responsive.
function softwareGL() {
  const gl = document.createElement("canvas").getContext("webgl2");
  if (!gl) return false;
  const debug = gl.getExtension("WEBGL_debug_renderer_info");
  const name = String(debug ? gl.getParameter(debug.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER));
  gl.getExtension("WEBGL_lose_context")?.loseContext();
  return /swiftshader|llvmpipe|software/i.test(name);
}

export class Scene3D {
  constructor(container, labels, post, getSnapshot) {
    this.container = container;
    this.labelLayer = labels;
    this.post = post;
    this.getSnapshot = getSnapshot;
    this.software = softwareGL();
    this.renderer = new THREE.WebGLRenderer({ antialias: !this.software });
    // software GL draws a quarter of the pixels (its cost is the fill), upscaled by the browser
    this.renderer.setPixelRatio(this.software ? SOFTWARE_PIXEL_RATIO : window.devicePixelRatio || 1);
    this.minFrameMs = this.software ? SOFTWARE_FRAME_MS : 0;
    container.prepend(this.renderer.domElement);
    this.canvas = this.renderer.domElement;
    this.canvas.setAttribute("aria-label", "3D view: drag the orange handle to push the arm; drag elsewhere to orbit");
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0xf7f8fa);
    this.camera = new THREE.PerspectiveCamera(40, 1, 0.02, 20);
    this.camera.up.set(0, 0, 1);
    this.camera.position.set(1.55, -1.35, 1.05);
    this.controls = new OrbitControls(this.camera, this.canvas);
    this.controls.target.set(0.4, 0.0, 0.15);
    // never under the table, nor level with the hand: the drag's ray must meet the plane at its height
    this.controls.maxPolarAngle = MAX_POLAR_RAD;
    this.controls.maxDistance = 6;
    this.controls.update();
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x8c8c99, 1.6));
    const sun = new THREE.DirectionalLight(0xffffff, 1.8);
    sun.position.set(1, -1.5, 3);
    this.scene.add(sun);
    const grid = new THREE.GridHelper(2, 20, 0xc9ccd3, 0xe3e6eb);
    grid.rotateX(Math.PI / 2);
    grid.position.set(0.3, 0, 0.001);
    this.scene.add(grid);
    this.scene.add(new THREE.AxesHelper(0.15));

    this.bodies = [];          // one group per model body, posed from each snapshot
    this.armMeshes = 0;
    this.objects = new Map();  // name -> {mesh, bar, label}
    this.particles = new THREE.Points(new THREE.BufferGeometry(),
      new THREE.PointsMaterial({ color: COLORS.particle, size: 0.012, transparent: true, opacity: 0.55 }));
    this.particles.geometry.setAttribute("position", new THREE.BufferAttribute(new Float32Array(3 * MAX_PARTICLES), 3));
    this.particles.frustumCulled = false;
    this.scene.add(this.particles);
    this.estimate = new THREE.Mesh(new THREE.OctahedronGeometry(0.022), new THREE.MeshStandardMaterial({ color: COLORS.estimate }));
    this.scene.add(this.estimate);
    this.goal = new THREE.Group();
    this.goalMarker = new THREE.Mesh(new THREE.SphereGeometry(0.03, 16, 12),
      new THREE.MeshBasicMaterial({ color: COLORS.goal, wireframe: true }));
    this.goalPath = new THREE.Line(new THREE.BufferGeometry(), new THREE.LineDashedMaterial({ color: COLORS.goal, dashSize: 0.02, gapSize: 0.012 }));
    this.goalMarks = new THREE.Points(new THREE.BufferGeometry(), new THREE.PointsMaterial({ color: COLORS.goal, size: 0.014 }));
    this.goal.add(this.goalMarker, this.goalPath, this.goalMarks);
    this.scene.add(this.goal);
    this.handle = new THREE.Mesh(new THREE.SphereGeometry(HANDLE_M, 24, 16),
      new THREE.MeshStandardMaterial({ color: COLORS.handle, emissive: 0x501000, transparent: true, opacity: 0.9,
                                       depthTest: false }));
    this.handle.renderOrder = 10;   // drawn over the flange it sits in, so it can always be grabbed
    this.scene.add(this.handle);
    this.arrow = new THREE.ArrowHelper(new THREE.Vector3(1, 0, 0), new THREE.Vector3(), 0.1, COLORS.force, 0.03, 0.018);
    this.scene.add(this.arrow);
    this.spring = new THREE.Line(new THREE.BufferGeometry().setFromPoints([new THREE.Vector3(), new THREE.Vector3()]),
      new THREE.LineDashedMaterial({ color: COLORS.force, dashSize: 0.015, gapSize: 0.01 }));
    this.springEnd = new THREE.Mesh(new THREE.SphereGeometry(0.01, 12, 8), new THREE.MeshBasicMaterial({ color: COLORS.force }));
    this.scene.add(this.spring, this.springEnd);
    this.raycaster = new THREE.Raycaster();
    this.dsGain = 1.0;
    this.drag = null;
    this.hover = false;
    this.canvas.addEventListener("pointerdown", (e) => this.down(e), { capture: true });  // before the orbit's
    this.canvas.addEventListener("pointermove", (e) => this.move(e));
    this.canvas.addEventListener("pointerup", (e) => this.up(e));
    this.canvas.addEventListener("pointercancel", (e) => this.up(e));
    this.canvas.addEventListener("lostpointercapture", (e) => this.up(e));
    this.controls.addEventListener("change", () => this.render());
    this.resize();
  }

  setModel(model) {
    for (const group of this.bodies) this.scene.remove(group);
    this.bodies = model.bodies.map((name) => {
      const group = new THREE.Group();
      group.name = name;
      this.scene.add(group);
      return group;
    });
    this.armMeshes = 0;
    for (const geom of model.geoms) {
      const mesh = geomMesh(geom, model.meshes);
      if (mesh) { this.bodies[geom.body].add(mesh); this.armMeshes++; }
    }
    this.dsGain = model.ds_gain_pos || 1.0;
    this.render();
  }

  resize() {
    const rect = this.container.getBoundingClientRect();
    this.width = Math.max(1, rect.width);
    this.height = Math.max(1, rect.height);
    this.renderer.setSize(this.width, this.height);
    this.camera.aspect = this.width / this.height;
    this.camera.updateProjectionMatrix();
    this.render();
  }

  // -- the state ----------------------------------------------------------------------------------------
  update(snap, goal) {
    this.snap = snap;
    this.lastGoal = goal;
    (snap.bodies || []).forEach((pose, i) => {
      const group = this.bodies[i];
      if (!group) return;
      group.position.set(pose[0], pose[1], pose[2]);
      group.quaternion.set(pose[4], pose[5], pose[6], pose[3]);
    });
    this.updateObjects(snap);
    const points = snap.particles || [];
    const buffer = this.particles.geometry.attributes.position;
    const n = Math.min(points.length, MAX_PARTICLES);
    for (let i = 0; i < n; i++) buffer.setXYZ(i, points[i][0], points[i][1], points[i][2]);
    buffer.needsUpdate = true;
    this.particles.geometry.setDrawRange(0, n);
    this.estimate.visible = !!snap.estimate && Object.keys(snap.mass || {}).length > 0;
    if (snap.estimate) this.estimate.position.copy(vec(snap.estimate));
    this.updateGoal(goal);
    const ee = vec(snap.ee_position);
    this.handle.position.copy(ee);
    this.handle.scale.setScalar(this.hover || this.drag || snap.drag ? 1.25 : 1);
    const f = vec(snap.human_force || [0, 0, 0]);
    this.arrow.visible = f.length() > 0.5;
    if (this.arrow.visible) {
      this.arrow.position.copy(ee);
      this.arrow.setDirection(f.clone().normalize());
      this.arrow.setLength(Math.max(FORCE_M_PER_N * f.length(), 0.04), 0.03, 0.018);
    }
    this.spring.visible = this.springEnd.visible = !!snap.drag;
    if (snap.drag) {
      const target = vec(snap.drag.target);
      this.spring.geometry.setFromPoints([ee, target]);
      this.spring.computeLineDistances();
      this.springEnd.position.copy(target);
    }
    this.render();
  }

  updateObjects(snap) {
    const seen = new Set();
    for (const [name, obj] of Object.entries(snap.objects || {})) {
      seen.add(name);
      let entry = this.objects.get(name);
      if (!entry) {
        const mesh = objectMesh(obj.category);
        const bar = new THREE.Mesh(new THREE.BoxGeometry(0.02, 0.02, 1).translate(0, 0, 0.5),
          new THREE.MeshStandardMaterial({ color: COLORS.mass, transparent: true, opacity: 0.7 }));
        const label = document.createElement("div");
        label.className = "label3d";
        label.textContent = name;
        this.labelLayer.appendChild(label);
        entry = { mesh, bar, label, category: obj.category };
        this.scene.add(mesh, bar);
        this.objects.set(name, entry);
      }
      entry.mesh.position.copy(vec(obj.position));
      const held = name === snap.robot_holding;
      entry.mesh.material.emissive = new THREE.Color(name === snap.human_approaching ? COLORS.person : held ? 0x333333 : 0x000000);
      const mass = (snap.mass || {})[name] || 0;
      entry.bar.visible = mass > 0.005;
      entry.bar.position.copy(vec(obj.position)).add(new THREE.Vector3(0, 0, entry.category === "A" ? 0.11 : 0.04));
      entry.bar.scale.set(1, 1, Math.max(MASS_BAR_M * mass, 1e-3));
      entry.label.textContent = held ? `${name} (held)` : mass > 0.005 ? `${name} · ${mass.toFixed(2)}` : name;
    }
    for (const [name, entry] of this.objects) {
      if (seen.has(name)) continue;
      this.scene.remove(entry.mesh, entry.bar);
      entry.label.remove();
      this.objects.delete(name);
    }
  }

  // The planned attractor, and the path the action's DS takes to it from where the action started:
  // x(t) = x* + e^{a t} (x0 − x*), a mark every DS_MARK_S (grey once the person corrected it).
  updateGoal(goal) {
    this.goal.visible = !!(goal && goal.attractor);
    if (!this.goal.visible) return;
    const color = goal.corrected ? COLORS.goalOld : COLORS.goal;
    for (const part of [this.goalMarker, this.goalPath, this.goalMarks]) part.material.color.setHex(color);
    const target = vec(goal.attractor);
    this.goalMarker.position.copy(target);
    const start = vec(goal.start || this.snap.ee_position);
    const marks = [];
    for (let t = 0; t <= 6; t += DS_MARK_S) marks.push(target.clone().lerp(start, Math.exp(-this.dsGain * t)));
    this.goalPath.geometry.setFromPoints([start, target]);
    this.goalPath.computeLineDistances();
    this.goalMarks.geometry.setFromPoints(marks);
  }

  // at most one frame per display refresh, however often the state comes (software GL is slow)
  render() {
    if (this.frameRequested) return;
    this.frameRequested = true;
    const wait = Math.max(0, (this.lastFrame || 0) + this.minFrameMs - performance.now());
    setTimeout(() => requestAnimationFrame(() => {
      this.frameRequested = false;
      this.lastFrame = performance.now();
      const t0 = performance.now();
      this.renderer.render(this.scene, this.camera);
      this.placeLabels();
      this.frames = (this.frames || 0) + 1;
      this.renderMs = performance.now() - t0;
    }), wait);
  }

  placeLabels() {
    for (const entry of this.objects.values()) {
      const p = this.toClientLocal(entry.mesh.position.clone().add(new THREE.Vector3(0, 0, 0.13)));
      entry.label.style.transform = `translate(${p.x.toFixed(1)}px, ${p.y.toFixed(1)}px) translate(-50%, -100%)`;
    }
  }

  // -- screen <-> world -----------------------------------------------------------------------------------
  toClientLocal(p) {
    const v = p.clone().project(this.camera);
    return { x: (v.x + 1) / 2 * this.width, y: (1 - v.y) / 2 * this.height };
  }

  toClient(p) {   // world (3,) m -> viewport px
    const rect = this.canvas.getBoundingClientRect();
    const local = this.toClientLocal(vec(p));
    return { x: rect.left + local.x, y: rect.top + local.y };
  }

  rayAt(e) {
    const rect = this.canvas.getBoundingClientRect();
    const ndc = new THREE.Vector2(((e.clientX - rect.left) / rect.width) * 2 - 1, -((e.clientY - rect.top) / rect.height) * 2 + 1);
    this.raycaster.setFromCamera(ndc, this.camera);
    return this.raycaster.ray;
  }

  nearHandle(e) {
    if (!this.snap) return false;
    if (this.raycaster.intersectObject(this.handle).length) return true;
    const c = this.toClient(this.snap.ee_position);
    return Math.hypot(e.clientX - c.x, e.clientY - c.y) <= GRAB_SLACK_PX;
  }

  // -- the drag: press on the handle, move, release. The cursor's ray meets a horizontal plane at the
  // hand's height (with Shift: a vertical plane facing the camera), and the grab offset is kept.
  dragPlane(ee, vertical) {
    if (!vertical) return new THREE.Plane(new THREE.Vector3(0, 0, 1), -ee.z);
    const facing = new THREE.Vector3().subVectors(this.camera.position, ee).setZ(0).normalize();
    return new THREE.Plane().setFromNormalAndCoplanarPoint(facing, ee);
  }

  down(e) {
    this.rayAt(e);
    if (e.button !== 0 || !this.nearHandle(e)) return;
    const ee = vec(this.snap.ee_position);
    const plane = this.dragPlane(ee, e.shiftKey);
    const hit = this.raycaster.ray.intersectPlane(plane, new THREE.Vector3());
    if (!hit) return;
    this.controls.enabled = false;                 // the orbit's own pointerdown, after this one, does nothing
    this.drag = { id: e.pointerId, plane, offset: ee.clone().sub(hit), target: ee.clone(), sent: 0 };
    this.canvas.setPointerCapture(e.pointerId);
    this.canvas.classList.add("dragging");
    this.timer = setInterval(() => this.send(true), DRAG_RESEND_MS);
    e.preventDefault();
    e.stopImmediatePropagation();
  }

  move(e) {
    const ray = this.rayAt(e);
    if (!this.drag) {
      const hover = this.nearHandle(e);
      if (hover !== this.hover) { this.hover = hover; this.canvas.classList.toggle("grab", hover); if (this.snap) this.update(this.snap, this.lastGoal); }
      return;
    }
    const hit = ray.intersectPlane(this.drag.plane, new THREE.Vector3());
    if (!hit) return;
    this.drag.target = hit.add(this.drag.offset);
    this.send(false);
  }

  send(renew) {
    const d = this.drag;
    if (!d) return;
    const now = performance.now();
    if (!renew && now - d.sent < DRAG_MIN_GAP_MS) return;   // the resend timer delivers the latest target
    d.sent = now;
    this.post("/drag", { target: d.target.toArray().map((v) => Math.round(v * 1e4) / 1e4) });
  }

  up(e) {
    if (!this.drag || (e.pointerId !== undefined && e.pointerId !== this.drag.id)) return;
    clearInterval(this.timer);
    this.drag = null;
    this.controls.enabled = true;
    this.canvas.classList.remove("dragging");
    this.post("/release", {});
  }

  // -- for tests: what WebGL drew --------------------------------------------------------------------------
  info() {
    const gl = this.renderer.getContext();
    return { webgl2: typeof WebGL2RenderingContext !== "undefined" && gl instanceof WebGL2RenderingContext,
             renderer: gl.getParameter(gl.RENDERER), armMeshes: this.armMeshes, bodies: this.bodies.length,
             objects: this.objects.size, calls: this.renderer.info.render.calls,
             triangles: this.renderer.info.render.triangles, frames: this.frames || 0, renderMs: this.renderMs,
             software: this.software };
  }

  pixelAt(p) {   // [r, g, b, a] where world point p (3,) m appears, in a frame drawn now (read before it is shown)
    this.renderer.render(this.scene, this.camera);
    const gl = this.renderer.getContext();
    const local = this.toClientLocal(vec(p));
    const ratio = this.renderer.getPixelRatio();
    const out = new Uint8Array(4);
    gl.readPixels(Math.round(local.x * ratio), Math.round((this.height - local.y) * ratio), 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, out);
    return Array.from(out);
  }
}
