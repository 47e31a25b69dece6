// The operator's live 3-D view (three.js, vendored): the arm as measured (solid) and as
// commanded (faint), the cell's fixtures, the people (the binding one red, with its S_p
// shell), the current order's planned TCP path. The page's script sets window.cellScene
// (GET /api/operator/cell) and window.armState (the stream's "arm"); this module reads them
// every frame. Base frame, z up, metres. Drag or arrow keys orbit, wheel or +/- zoom.
import * as THREE from "/static/vendor/three.module.js";

const canvas = document.getElementById("arm3d");
const renderer = new THREE.WebGLRenderer({ canvas, antialias: false });
renderer.setPixelRatio(1);
const scene = new THREE.Scene();
scene.background = new THREE.Color("#fdfaf6");
const camera = new THREE.PerspectiveCamera(45, 2, 0.01, 50);
camera.up.set(0, 0, 1);
scene.add(new THREE.HemisphereLight(0xffffff, 0x8a7f72, 2.2));
const sun = new THREE.DirectionalLight(0xffffff, 1.6);
sun.position.set(2, -3, 4);
scene.add(sun);

const orbit = { az: -0.9, el: 0.5, dist: 3.2, target: new THREE.Vector3(0.6, 0, 0.4), moved: false };
let dirty = true;  // something changed: draw the next frame (a still scene is not redrawn)
function place() {
  dirty = true;
  orbit.el = Math.min(1.5, Math.max(-0.2, orbit.el));
  orbit.dist = Math.min(12, Math.max(0.4, orbit.dist));
  const c = Math.cos(orbit.el);
  camera.position.set(orbit.target.x + orbit.dist * c * Math.cos(orbit.az),
    orbit.target.y + orbit.dist * c * Math.sin(orbit.az), orbit.target.z + orbit.dist * Math.sin(orbit.el));
  camera.lookAt(orbit.target);
}
let drag = null;
canvas.addEventListener("pointerdown", (e) => { drag = [e.clientX, e.clientY]; canvas.setPointerCapture(e.pointerId); });
canvas.addEventListener("pointerup", () => { drag = null; });
canvas.addEventListener("pointermove", (e) => {
  if (!drag) return;
  orbit.moved = true;
  orbit.az -= (e.clientX - drag[0]) * 0.01;
  orbit.el += (e.clientY - drag[1]) * 0.01;
  drag = [e.clientX, e.clientY];
  place();
});
canvas.addEventListener("wheel", (e) => { e.preventDefault(); orbit.dist *= Math.exp(e.deltaY * 0.001); orbit.moved = true; place(); }, { passive: false });
canvas.addEventListener("keydown", (e) => {
  const k = { ArrowLeft: () => { orbit.az += 0.1; }, ArrowRight: () => { orbit.az -= 0.1; },
    ArrowUp: () => { orbit.el += 0.1; }, ArrowDown: () => { orbit.el -= 0.1; },
    "+": () => { orbit.dist /= 1.15; }, "=": () => { orbit.dist /= 1.15; }, "-": () => { orbit.dist *= 1.15; } }[e.key];
  if (k) { e.preventDefault(); k(); orbit.moved = true; place(); }
});
place();

const mat = (color, opacity = 1) => new THREE.MeshLambertMaterial({ color, transparent: opacity < 1,
  opacity, depthWrite: opacity >= 1 });
const CYL = new THREE.CylinderGeometry(1, 1, 1, 16);
const BALL = new THREE.SphereGeometry(1, 20, 14);
const Y = new THREE.Vector3(0, 1, 0);

// One drawn arm: four capsules (cylinder + joint balls) and the cone's sphere at the TCP.
class ArmMesh {
  constructor(color, opacity) {
    this.group = new THREE.Group();
    this.links = [];
    this.balls = [];
    const m = mat(color, opacity);
    for (let i = 0; i < 4; i++) this.links.push(this.add(new THREE.Mesh(CYL, m)));
    for (let i = 0; i < 5; i++) this.balls.push(this.add(new THREE.Mesh(BALL, m)));
    this.cone = this.add(new THREE.Mesh(BALL, mat("#d9a25f", opacity)));
    scene.add(this.group);
  }
  add(mesh) { this.group.add(mesh); return mesh; }
  set(pts, radii, coneR) {
    this.group.visible = !!pts;
    if (!pts) return;
    const P = pts.map((p) => new THREE.Vector3(p[0], p[1], p[2]));
    for (let i = 0; i < 4; i++) {
      const a = P[i], b = P[i + 1], r = radii[i], d = b.clone().sub(a), len = d.length();
      const link = this.links[i];
      link.visible = len > 1e-6;
      link.position.copy(a).add(b).multiplyScalar(0.5);
      link.scale.set(r, Math.max(len, 1e-6), r);
      if (len > 1e-6) link.quaternion.setFromUnitVectors(Y, d.divideScalar(len));
    }
    for (let i = 0; i < 5; i++) {
      this.balls[i].position.copy(P[i]);
      this.balls[i].scale.setScalar(radii[Math.min(i, 3)] * (i === 0 ? 1.6 : 1));
    }
    this.cone.position.copy(P[5]);
    this.cone.scale.setScalar(coneR);
  }
}
const measured = new ArmMesh("#c2410c", 1);
const commanded = new ArmMesh("#2563eb", 0.22);

let fixtures = null, cellDrawn = null;
function drawCell(cell) {
  if (fixtures) scene.remove(fixtures);
  fixtures = new THREE.Group();
  const boxMat = mat("#a8a29e", 0.55);
  for (const b of cell.boxes) {
    const m = new THREE.Mesh(new THREE.BoxGeometry(2 * b.half[0], 2 * b.half[1], 2 * b.half[2]), boxMat);
    const R = b.rotation;
    const M = new THREE.Matrix4().set(R[0][0], R[0][1], R[0][2], b.center[0], R[1][0], R[1][1], R[1][2], b.center[1],
      R[2][0], R[2][1], R[2][2], b.center[2], 0, 0, 0, 1);
    m.applyMatrix4(M);
    m.name = b.name;
    fixtures.add(m);
  }
  const grid = new THREE.GridHelper(4, 20, 0xb8aea3, 0xe2dad1);
  grid.rotation.x = Math.PI / 2;
  grid.position.z = cell.floor_z_m ?? 0;
  fixtures.add(grid);
  for (const s of cell.stations) {
    const dot = new THREE.Mesh(BALL, mat("#15803d", 0.5));
    dot.position.set(...s.tcp_m);
    dot.scale.setScalar(0.012);
    fixtures.add(dot);
  }
  scene.add(fixtures);
  cellDrawn = cell;
  if (!orbit.moved) {  // frame the cell: its boxes and stations
    const box = new THREE.Box3();
    for (const b of cell.boxes) box.expandByPoint(new THREE.Vector3(...b.center));
    for (const s of cell.stations) box.expandByPoint(new THREE.Vector3(...s.tcp_m));
    box.expandByPoint(new THREE.Vector3(0, 0, 0));
    box.getCenter(orbit.target);
    orbit.dist = 1.5 * Math.max(0.3, box.getSize(new THREE.Vector3()).length());
    place();
  }
}

const pathLine = new THREE.Line(new THREE.BufferGeometry(), new THREE.LineBasicMaterial({ color: "#7c3aed" }));
scene.add(pathLine);
let pathDrawn = null;
function drawPath(path) {
  if (path === pathDrawn) return;
  pathDrawn = path;
  pathLine.geometry.dispose();
  pathLine.geometry = new THREE.BufferGeometry().setFromPoints((path || []).map((p) => new THREE.Vector3(...p)));
}

const people = new THREE.Group();
scene.add(people);
const PERSON = mat("#0e7490", 0.6), BINDING = mat("#b91c1c", 0.75), SHELL = mat("#b91c1c", 0.12);
let peopleKey = "";
function drawPeople(arm) {
  const slowed = arm.order_id && arm.rate !== undefined && arm.rate < 0.999;
  const list = arm.people || [];
  const key = JSON.stringify([list, slowed, arm.binding, arm.protective_m]);
  if (key === peopleKey) return;
  peopleKey = key;
  people.clear();
  for (const p of list) {
    const binding = p.name === arm.binding;
    const ball = new THREE.Mesh(BALL, binding && slowed ? BINDING : PERSON);
    ball.position.set(...p.center);
    ball.scale.setScalar(p.radius);
    people.add(ball);
    if (binding && arm.protective_m) {
      const shell = new THREE.Mesh(BALL, SHELL);
      shell.position.set(...p.center);
      shell.scale.setScalar(p.radius + arm.protective_m);
      people.add(shell);
    }
  }
}

// A replay (window.replayState = {data: GET /api/operator/replay/ID, start: ms, speed}):
// cycle time τ runs at `speed`, plan time σ(τ) follows the order's SSM knots, the arm is the
// plan's at σ. The live stream keeps arriving meanwhile and is drawn again when it ends.
function interp(xs, ys, x) {
  if (x <= xs[0]) return ys[0];
  for (let i = 1; i < xs.length; i++) {
    if (x <= xs[i]) return xs[i] === xs[i - 1] ? ys[i] : ys[i - 1] + (ys[i] - ys[i - 1]) * (x - xs[i - 1]) / (xs[i] - xs[i - 1]);
  }
  return ys[ys.length - 1];
}
function replayFrame(now) {
  const r = window.replayState, d = r.data, cell = window.cellScene;
  const knots = d.timing, tau = Math.min(knots[knots.length - 1][0], (now - r.start) / 1000 * r.speed);
  const sigma = interp(knots.map((k) => k[0]), knots.map((k) => k[1]), tau);
  const f = (d.points_m.length - 1) * sigma / d.cycle_s, i = Math.min(d.points_m.length - 2, Math.floor(f));
  r.tau = tau; r.sigma = sigma; r.done = tau >= knots[knots.length - 1][0];
  if (cell && cell !== cellDrawn) drawCell(cell);
  drawPath(d.path_m);
  people.clear(); peopleKey = "";
  if (cell) {
    measured.set(lerpPts(d.points_m[i], d.points_m[i + 1], f - i), cell.link_radius_m, cell.cone_radius_m);
    commanded.set(null);
  }
  resize();
  renderer.render(scene, camera);
  stats.rendered++;
  lastArm = null; dirty = true;  // the live arm is drawn again after the replay
  if (r.onframe) r.onframe(r);
}

// Between two stream frames the arm is moved linearly over the time the last frame took to
// come (so a moving arm is drawn on every animation frame), then exactly to the frame's
// points: a held arm gives identical frames and is not redrawn.
const TWEEN_MIN_MS = 50, TWEEN_MAX_MS = 1000;
let from = null, to = null, toCmd = null, t0 = 0, tween = 250;
let lastArm = null;
function lerpPts(a, b, s) { return a.map((p, i) => p.map((x, j) => x + (b[i][j] - x) * s)); }

// animation frames, frames drawn, their cost [ms], arm states received
const stats = { frames: 0, rendered: 0, renderMs: 0, states: 0 };
window.view3d = stats;
function resize() {
  const w = canvas.clientWidth, h = canvas.clientHeight;
  if (canvas.width !== w || canvas.height !== h) {
    dirty = true;
    renderer.setSize(w, h, false);
    camera.aspect = w / Math.max(1, h);
    camera.updateProjectionMatrix();
  }
}
function frame(now) {
  requestAnimationFrame(frame);
  stats.frames++;
  if (canvas.offsetParent === null) return;  // hidden (signed out)
  if (window.replayState) { replayFrame(now); return; }
  const cell = window.cellScene;
  if (cell && cell !== cellDrawn) drawCell(cell);
  const arm = window.armState;
  if (arm && arm !== lastArm) {
    lastArm = arm;
    stats.states++;
    const shown = to && from ? lerpPts(from, to, Math.min(1, (now - t0) / tween)) : to;
    tween = Math.min(TWEEN_MAX_MS, Math.max(TWEEN_MIN_MS, now - t0));
    from = shown && arm.points_m ? shown : arm.points_m;
    to = arm.points_m;
    toCmd = arm.points_cmd_m;
    t0 = now;
    drawPath(arm.path_m);
    drawPeople(arm);
    dirty = true;
  }
  const tweening = now - t0 < tween + 20 && JSON.stringify(from) !== JSON.stringify(to);
  resize();
  if (!dirty && !tweening && !window.view3dEveryFrame) return;  // (set by the benchmark)
  dirty = false;
  if (cell) {
    const r = cell.link_radius_m, cr = cell.cone_radius_m;
    const s = Math.min(1, (now - t0) / tween);
    measured.set(to && from ? (s >= 1 ? to : lerpPts(from, to, s)) : to, r, cr);
    commanded.set(toCmd, r.map((x) => x * 1.15), cr * 1.15);
  }
  const r0 = performance.now();
  renderer.render(scene, camera);
  stats.renderMs += performance.now() - r0;
  stats.rendered++;
}
requestAnimationFrame(frame);
