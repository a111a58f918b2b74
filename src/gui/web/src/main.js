// The page of `graspkit gui`. It holds the state (hand, sliders, object, grasp),
// sends it to the server on every change and draws what the server answers: all
// geometry and numbers are computed by the library; the page only draws.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

const $ = (id) => document.getElementById(id);

// ---------------------------------------------------------------- server
class ApiError extends Error {}

async function api(path, body, { raw = false, method } = {}) {
  const init = { method: method || (body === undefined ? 'GET' : 'POST') };
  if (body !== undefined) {
    init.body = body instanceof Blob || body instanceof ArrayBuffer ? body : JSON.stringify(body);
    init.headers = { 'Content-Type': body instanceof Blob || body instanceof ArrayBuffer ? 'application/octet-stream' : 'application/json' };
  }
  const res = await fetch(path, init);
  if (!res.ok) {
    let message = `${res.status} ${res.statusText}`;
    try { message = (await res.json()).error || message; } catch (_) { /* not JSON */ }
    throw new ApiError(message);
  }
  if (raw) return res.blob();
  return res.json();
}

function showError(e) {
  const box = $('error');
  if (e) {
    box.textContent = e instanceof Error ? e.message : String(e);
    box.hidden = false;
  } else {
    box.hidden = true;
    box.textContent = '';
  }
}

function status(text) { $('status').textContent = text; }

// ---------------------------------------------------------------- state
const gk = {
  info: null, // the hand's info (joints, santello count, size)
  state: null, // the state sent to the server
  last: null, // the last update answer
  meshes: {}, // uploaded meshes by id: {vertices, triangles}
  recording: null,
  timings: { roundtrip: [], render: [], rebuild: [], draw: [], readouts: [], frame: [], server: [] },
  updates: 0,
  ready: false,
};
window.graspkit = gk;

// ---------------------------------------------------------------- 3-D view
const holder = $('canvas-holder');
// The WebGL renderer's name, and whether it is a software rasteriser (no GPU:
// SwiftShader, llvmpipe), which computes every multisampled pixel on the CPU: there
// the view is drawn without multisample antialiasing, which costs it most of a frame.
const glRenderer = (() => {
  try {
    const gl = document.createElement('canvas').getContext('webgl2') || document.createElement('canvas').getContext('webgl');
    if (!gl) return '';
    const info = gl.getExtension('WEBGL_debug_renderer_info');
    const name = String(gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
    const lose = gl.getExtension('WEBGL_lose_context');
    if (lose) lose.loseContext();
    return name;
  } catch (_) { return ''; }
})();
const softwareRaster = /swiftshader|llvmpipe|softpipe|software/i.test(glRenderer);
gk.renderer = { name: glRenderer, software: softwareRaster, antialias: !softwareRaster };
const renderer = new THREE.WebGLRenderer({ antialias: !softwareRaster, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio || 1);
renderer.setClearColor(0xf7f8fa, 1);
holder.appendChild(renderer.domElement);
const scene = new THREE.Scene();
// Z up, as the hand models and the figures of `plot`.
THREE.Object3D.DEFAULT_UP.set(0, 0, 1);
const camera = new THREE.PerspectiveCamera(35, 1, 0.01, 1e7);
camera.up.set(0, 0, 1);
const controls = new OrbitControls(camera, renderer.domElement);
controls.enableDamping = false;
controls.addEventListener('change', () => draw());
scene.add(new THREE.HemisphereLight(0xffffff, 0x8899aa, 1.6));
const sun = new THREE.DirectionalLight(0xffffff, 1.4);
scene.add(sun);
const dynamic = new THREE.Group();
scene.add(dynamic);

const unitCylinder = new THREE.CylinderGeometry(1, 1, 1, 20, 1);
const unitSphere = new THREE.SphereGeometry(1, 24, 16);
const unitCone = new THREE.ConeGeometry(1, 1, 28, 1, true);
// Physically based shading where a GPU draws; Lambert's cheaper diffuse shading on a
// software rasteriser, where every fragment of PBR shading costs CPU time.
const material = (p) => {
  if (!softwareRaster) return new THREE.MeshStandardMaterial(p);
  const { roughness, metalness, ...lambert } = p;
  return new THREE.MeshLambertMaterial(lambert);
};
const mat = {
  link: material({ color: 0x6f8fb0, roughness: 0.55, metalness: 0.05 }),
  joint: material({ color: 0x2f4a66, roughness: 0.5 }),
  tip: material({ color: 0x1f3346, roughness: 0.5 }),
  palm: material({ color: 0x9fb6cc, roughness: 0.7, side: THREE.DoubleSide }),
  ghost: material({ color: 0xd08a2e, transparent: true, opacity: 0.45 }),
  object: material({ color: 0xc9b48a, transparent: true, opacity: 0.55, roughness: 0.8, side: THREE.DoubleSide, depthWrite: false }),
  live: material({ color: 0xe0402a }),
  contact: material({ color: 0xb0181a }),
  cone: material({ color: 0x3a9d5d, transparent: true, opacity: 0.28, side: THREE.DoubleSide, depthWrite: false }),
  ellipsoid: material({ color: 0x8a5cc2, transparent: true, opacity: 0.35, depthWrite: false }),
  rotEllipsoid: material({ color: 0x2ba3b5, transparent: true, opacity: 0.3, depthWrite: false }),
};
const Y = new THREE.Vector3(0, 1, 0);
const v = (a) => new THREE.Vector3(a[0], a[1], a[2]);

function segment(a, b, r, material) {
  const A = v(a); const B = v(b);
  const d = B.clone().sub(A); const len = d.length();
  if (!(len > 1e-12)) return;
  const position = A.clone().addScaledVector(d, 0.5);
  const rotation = new THREE.Quaternion().setFromUnitVectors(Y, d.normalize());
  instance(unitCylinder, material, position, rotation, new THREE.Vector3(r, len, r));
}

function ball(p, r, material) {
  instance(unitSphere, material, v(p), new THREE.Quaternion(), new THREE.Vector3(r, r, r));
}

// The links, joints, fingertips and contact points: many copies of two unit
// geometries, drawn as one instanced mesh per geometry and material (a draw call
// each instead of one per part).
const batches = new Map();
function instance(geometry, material, position, rotation, scale) {
  const key = `${geometry.uuid}/${material.uuid}`;
  if (!batches.has(key)) batches.set(key, { geometry, material, matrices: [] });
  batches.get(key).matrices.push(new THREE.Matrix4().compose(position, rotation, scale));
}
function flushInstances() {
  for (const { geometry, material, matrices } of batches.values()) {
    const m = new THREE.InstancedMesh(geometry, material, matrices.length);
    matrices.forEach((x, i) => m.setMatrixAt(i, x));
    m.instanceMatrix.needsUpdate = true;
    m.computeBoundingBox();
    m.computeBoundingSphere();
    dynamic.add(m);
  }
  batches.clear();
}

function arrow(from, vec, color, len) {
  const d = v(vec); const l = len ?? d.length();
  if (!(l > 1e-12)) return;
  const h = new THREE.ArrowHelper(d.clone().normalize(), v(from), l, color, 0.25 * l, 0.12 * l);
  dynamic.add(h);
}

function cone(apex, axis, height, mu) {
  const n = v(axis).normalize();
  const m = new THREE.Mesh(unitCone, mat.cone);
  const r = height * mu;
  m.scale.set(r, height, r);
  // ConeGeometry's apex is at +y/2: put it at the contact, opening along n.
  m.quaternion.setFromUnitVectors(Y, n.clone().negate());
  m.position.copy(v(apex)).addScaledVector(n, 0.5 * height);
  dynamic.add(m);
}

function drawHand(hand, size, material = mat.link) {
  for (const l of hand.links) {
    const r = Math.max(l.radius, 0.012 * size);
    segment(l.a, l.b, r, material);
    ball(l.a, r, material);
  }
  if (material !== mat.link) return;
  for (const p of hand.joints) ball(p, 0.018 * size, mat.joint);
  for (const p of hand.fingertips) ball(p, 0.02 * size, mat.tip);
  if (hand.palm && hand.palm.length >= 3) {
    const pts = hand.palm.map(v);
    const c = pts.reduce((s, p) => s.add(p), new THREE.Vector3()).multiplyScalar(1 / pts.length);
    const pos = [];
    for (let i = 0; i < pts.length; i++) {
      const a = pts[i]; const b = pts[(i + 1) % pts.length];
      pos.push(c.x, c.y, c.z, a.x, a.y, a.z, b.x, b.y, b.z);
    }
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.Float32BufferAttribute(pos, 3));
    g.computeVertexNormals();
    const m = new THREE.Mesh(g, mat.palm);
    m.userData.dispose = true;
    dynamic.add(m);
  }
}

// The object's geometry, kept while its shape and sizes stay (a slider move changes
// the pose only): rebuilding a 40-segment sphere at every update costs a frame.
let objectCache = { key: null, geometry: null };

function objectGeometry(o) {
  const key = JSON.stringify([o.shape, o.size, o.radius, o.height, o.shape === 'mesh' ? gk.state.object.mesh : null]);
  if (objectCache.key === key && objectCache.geometry) return objectCache.geometry;
  const g = buildObjectGeometry(o);
  if (objectCache.geometry) objectCache.geometry.dispose();
  objectCache = { key: g ? key : null, geometry: g };
  return g;
}

function objectMesh(o) {
  const g = objectGeometry(o);
  if (!g) return null;
  const mesh = new THREE.Mesh(g, mat.object);
  const p = o.pose;
  mesh.position.copy(v(p.position));
  mesh.quaternion.set(p.quaternion_xyzw[0], p.quaternion_xyzw[1], p.quaternion_xyzw[2], p.quaternion_xyzw[3]);
  return mesh;
}

function buildObjectGeometry(o) {
  let g;
  if (o.shape === 'box') g = new THREE.BoxGeometry(o.size[0], o.size[1], o.size[2]);
  else if (o.shape === 'sphere') g = new THREE.SphereGeometry(o.radius, 40, 24);
  else if (o.shape === 'cylinder') {
    g = new THREE.CylinderGeometry(o.radius, o.radius, o.height, 40);
    g.rotateX(Math.PI / 2); // the object's cylinder is along its local z
  } else if (o.shape === 'mesh') {
    const m = gk.meshes[gk.state.object.mesh];
    if (!m) return null;
    g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.Float32BufferAttribute(m.vertices, 3));
    g.setIndex(m.triangles);
    g.computeVertexNormals();
  } else return null;
  return g;
}

function ellipsoid(e, material) {
  const m = new THREE.Mesh(unitSphere, material);
  const [a, b, c] = e.axes.map(v);
  // Flat ellipsoids (rank < 3) keep a sliver of thickness to stay drawable.
  const eps = 1e-6 * Math.max(a.length(), b.length(), c.length(), 1e-9);
  for (const x of [a, b, c]) if (x.length() < eps) x.set(eps, eps, eps);
  const basis = new THREE.Matrix4().makeBasis(a, b, c);
  basis.setPosition(v(e.center));
  m.matrixAutoUpdate = false;
  m.matrix.copy(basis);
  dynamic.add(m);
}

function clearDynamic() {
  for (const c of [...dynamic.children]) {
    dynamic.remove(c);
    if (c.userData.dispose && c.geometry) c.geometry.dispose();
    if (c.dispose) c.dispose();
  }
}

function rebuild(frame) {
  clearDynamic();
  const size = frame.size;
  drawHand(frame.hand, size);
  if (frame.synergy_motion) drawHand({ links: frame.synergy_motion.links }, size, mat.ghost);
  if (frame.object) {
    const m = objectMesh(frame.object);
    if (m) dynamic.add(m);
  }
  for (const c of frame.live_contacts || []) ball(c.point, 0.022 * size, mat.live);
  const a = frame.analysis;
  const d = a && a.draw;
  const showForces = $('show-forces').checked;
  const showCones = $('show-cones').checked;
  const showEllipsoid = $('show-ellipsoid').checked;
  if (d) {
    for (const c of d.contacts) {
      ball(c.point, 0.028 * size, mat.contact);
      arrow(c.point, c.normal, 0x1565c0, 0.12 * size);
      if (showCones) cone(c.point, c.normal, 0.15 * size, d.mu);
    }
    if (showForces) for (const f of d.forces || []) arrow(f.from, f.vector, 0xd81b60);
    if (showEllipsoid) for (const e of d.ellipsoids || []) ellipsoid(e, e.kind === 'rotation' ? mat.rotEllipsoid : mat.ellipsoid);
  }
  if (frame.recorded) {
    for (const c of frame.contacts) {
      ball(c.point, 0.028 * size, mat.contact);
      arrow(c.point, c.normal, 0x1565c0, 0.12 * size);
    }
    if (showForces) for (const f of frame.forces) arrow(f.from, f.vector, 0xd81b60);
  }
  flushInstances();
}

function resize() {
  const w = holder.clientWidth || 800; const h = holder.clientHeight || 600;
  renderer.setSize(w, h, false);
  camera.aspect = w / h;
  camera.updateProjectionMatrix();
  draw();
}
window.addEventListener('resize', resize);

function draw() {
  sun.position.copy(camera.position);
  renderer.render(scene, camera);
  gk.drawn = { calls: renderer.info.render.calls, triangles: renderer.info.render.triangles };
}

// The four views of `plot`: MATLAB's view(3) (azimuth −37.5°, elevation 30°),
// front (along +y), top (along −z), side (along −x).
const VIEWS = {
  iso: (() => { const az = -37.5 * Math.PI / 180; const el = 30 * Math.PI / 180; return [Math.cos(el) * Math.sin(az), -Math.cos(el) * Math.cos(az), Math.sin(el)]; })(),
  front: [0, -1, 0],
  top: [0, 0, 1],
  side: [1, 0, 0],
};
function setView(name) {
  const box = new THREE.Box3().setFromObject(dynamic);
  if (box.isEmpty()) return;
  const c = box.getCenter(new THREE.Vector3());
  const r = box.getSize(new THREE.Vector3()).length() / 2;
  const dist = r / Math.sin((camera.fov * Math.PI) / 360) * 1.05;
  const dir = v(VIEWS[name]).normalize();
  camera.up.set(...(name === 'top' ? [0, 1, 0] : [0, 0, 1]));
  camera.position.copy(c).addScaledVector(dir, dist);
  camera.near = dist / 100; camera.far = dist * 100;
  camera.updateProjectionMatrix();
  controls.target.copy(c);
  controls.update();
  draw();
}
for (const b of document.querySelectorAll('#views button')) b.addEventListener('click', () => setView(b.dataset.view));

// ---------------------------------------------------------------- sliders
function slider(parent, { id, label, min, max, step, value, disabled, onInput }) {
  const l = document.createElement('label');
  const s = document.createElement('span'); s.textContent = label; s.title = label;
  const r = document.createElement('input');
  Object.assign(r, { type: 'range', id, min, max, step, value });
  r.disabled = !!disabled;
  const o = document.createElement('output'); o.textContent = Number(value).toFixed(3);
  r.addEventListener('input', () => { o.textContent = Number(r.value).toFixed(3); onInput(Number(r.value)); });
  l.append(s, r, o);
  parent.appendChild(l);
  return r;
}

function setSlider(id, value) {
  const r = $(id); if (!r) return;
  r.value = value;
  r.nextSibling.textContent = Number(value).toFixed(3);
}

function buildSliders() {
  const { info, state } = gk;
  const size = info.size;
  const joints = $('joint-sliders'); joints.textContent = '';
  info.joints.forEach((j, i) => {
    const lo = Number.isFinite(j.lower) ? j.lower : -Math.PI; const hi = Number.isFinite(j.upper) ? j.upper : Math.PI;
    slider(joints, {
      id: `joint-${i}`, label: j.name, min: Math.min(lo, state.q0[i]), max: Math.max(hi, state.q0[i]), step: (hi - lo) / 400 || 0.001,
      value: state.q0[i], disabled: j.mimic, onInput: (x) => { state.q0[i] = x; requestUpdate(); },
    });
  });
  // A loaded scenario's synergy matrix (one slider per column), else the hand's
  // Santello synergies.
  const available = state.synergy_matrix ? state.synergy_matrix[0].length : info.santello;
  const sc = $('synergy-count'); sc.textContent = '';
  for (let n = 0; n <= available; n++) sc.add(new Option(String(n), String(n), false, n === state.synergies));
  $('synergy-count-label').hidden = available === 0;
  $('synergy-source').textContent = state.synergy_matrix ? 'scenario synergies' : 'Santello synergies';
  buildSynergySliders();
  const wrist = $('wrist-sliders'); wrist.textContent = '';
  poseSliders(wrist, 'wrist', state.wrist, size);
  const op = $('object-pose'); op.textContent = '';
  poseSliders(op, 'object', state.object.pose, size);
  buildObjectSizes();
}

function buildSynergySliders() {
  const { state } = gk;
  const box = $('synergy-sliders'); box.textContent = '';
  const sm = $('synergy-motion'); sm.textContent = ''; sm.add(new Option('none', ''));
  for (let i = 0; i < state.synergies; i++) {
    slider(box, { id: `syn-${i}`, label: `z${i + 1}`, min: -3, max: 3, step: 0.01, value: state.z[i] ?? 0, onInput: (x) => { state.z[i] = x; requestUpdate(); } });
    sm.add(new Option(`synergy ${i + 1}`, String(i)));
  }
}

function poseSliders(parent, prefix, pose, size) {
  const names = ['x', 'y', 'z'];
  names.forEach((n, k) => slider(parent, {
    id: `${prefix}-${n}`, label: n, min: pose.position[k] - 1.5 * size, max: pose.position[k] + 1.5 * size, step: size / 500, value: pose.position[k],
    onInput: (x) => { pose.position[k] = x; requestUpdate(); },
  }));
  ['roll', 'pitch', 'yaw'].forEach((n, k) => slider(parent, {
    id: `${prefix}-${n}`, label: n, min: -Math.PI, max: Math.PI, step: 0.005, value: pose.rpy[k],
    onInput: (x) => { pose.rpy[k] = x; requestUpdate(); },
  }));
}

function buildObjectSizes() {
  const o = gk.state.object;
  const box = $('object-sizes'); box.textContent = '';
  const field = (label, get, set) => {
    const l = document.createElement('label'); l.textContent = label;
    const i = document.createElement('input'); Object.assign(i, { type: 'number', step: 'any', value: get() });
    i.id = `object-${label}`;
    i.addEventListener('change', () => { set(Number(i.value)); requestUpdate(); });
    l.appendChild(i); box.appendChild(l);
  };
  const s = gk.info.size * 0.4;
  if (o.shape === 'box') { o.size ||= [s, s, s]; ['x', 'y', 'z'].forEach((n, k) => field(n, () => o.size[k], (x) => { o.size[k] = x; })); }
  if (o.shape === 'sphere' || o.shape === 'cylinder') { o.radius ||= s / 2; field('radius', () => o.radius, (x) => { o.radius = x; }); }
  if (o.shape === 'cylinder') { o.height ||= s; field('height', () => o.height, (x) => { o.height = x; }); }
}

// ---------------------------------------------------------------- updates
let inFlight = false; let pending = false; let inputAt = null;

function requestUpdate() {
  if (inputAt === null) inputAt = performance.now();
  if (inFlight) { pending = true; return gk.updateDone; }
  gk.updateDone = runUpdate();
  return gk.updateDone;
}

async function runUpdate() {
  inFlight = true;
  try {
    do {
      pending = false;
      const started = inputAt ?? performance.now();
      inputAt = null;
      const sent = performance.now();
      let answer;
      try {
        answer = await api('/api/update', gk.state);
        showError(null);
      } catch (e) {
        showError(e);
        continue;
      }
      const received = performance.now();
      gk.last = answer;
      rebuild(answer);
      const rebuilt = performance.now();
      draw();
      const rendered = performance.now();
      showReadouts(answer);
      const drawn = performance.now();
      await new Promise((r) => requestAnimationFrame(() => r()));
      const frame = performance.now();
      const t = gk.timings;
      t.roundtrip.push(received - sent); t.render.push(drawn - received); t.frame.push(frame - started); t.server.push(answer.server_ms);
      t.rebuild.push(rebuilt - received); t.draw.push(rendered - rebuilt); t.readouts.push(drawn - rendered);
      for (const k of Object.keys(t)) if (t[k].length > 5000) t[k].shift();
      gk.updates += 1;
    } while (pending);
  } finally {
    inFlight = false;
  }
}

const fmt = (x) => (x === null || x === undefined ? '–' : typeof x === 'number' ? (Math.abs(x) >= 1e4 || (Math.abs(x) < 1e-3 && x !== 0) ? x.toExponential(4) : x.toFixed(5)) : String(x));

// The grasp's contact models in words: one, or how many of each.
function contactTypes(grasp) {
  const counts = new Map();
  for (const c of grasp) {
    const t = (c.type || gk.state.contact_type).replace('_', ' ');
    counts.set(t, (counts.get(t) || 0) + 1);
  }
  if (counts.size === 1) return [...counts.keys()][0];
  return [...counts].map(([t, n]) => `${n} ${t}`).join(', ');
}

function showReadouts(answer) {
  const live = answer.live_contacts || [];
  $('live-contacts').textContent = `${live.length} link(s) touching the object` + (live.length ? ': ' + live.map((c) => `f${c.finger} l${c.link}`).join(', ') : '');
  const g = gk.state.grasp;
  $('grasp-contacts').textContent = g.length ? `grasp: ${g.length} contacts (${contactTypes(g)})` : 'no grasp';
  const a = answer.analysis;
  const metric = $('metric').value;
  $('metric-name').textContent = $('metric').selectedOptions[0].textContent + ':';
  if (!a) {
    $('metric-value').textContent = '–';
    $('analysis-summary').textContent = g.length ? '' : 'Grasp to analyse.';
    $('G').textContent = ''; $('forces').textContent = '';
    return;
  }
  if (a.error) {
    $('metric-value').textContent = '–';
    $('analysis-summary').textContent = a.error;
    $('analysis-summary').dataset.error = a.error;
    return;
  }
  delete $('analysis-summary').dataset.error;
  const value = a.metrics[metric];
  $('metric-value').textContent = fmt(value);
  $('metric-value').dataset.value = value === null ? '' : String(value);
  $('analysis-summary').textContent = [
    `force closure: ${a.force_closure ? 'yes' : 'no'} (ε = ${fmt(a.ferrari_canny.epsilon)}, μ = ${a.ferrari_canny.mu})`,
    `internal forces: ${a.internal_forces_dim} dimensions; rigid-body motions: ${a.rb_dim}`,
    `forces: ${a.forces.status}${a.forces.friction_margin !== null && a.forces.friction_margin !== undefined ? `, friction margin ${fmt(a.forces.friction_margin)}` : ''}${a.forces.error ? ` (${a.forces.error})` : ''}`,
  ].join('\n');
  $('G').textContent = (a.G || []).map((r) => r.map((x) => x.toFixed(3).padStart(9)).join(' ')).join('\n');
  $('forces').textContent = (a.forces.contacts || []).map((c, i) => `#${i}: fn ${fmt(c.normal_force)}, ft [${c.tangential_force.map(fmt).join(', ')}]`).join('\n');
}

$('metric').addEventListener('change', () => gk.last && showReadouts(gk.last));
for (const id of ['show-forces', 'show-cones', 'show-ellipsoid']) $(id).addEventListener('change', () => { if (gk.last) { rebuild(gk.last); draw(); } });
$('synergy-motion').addEventListener('change', () => { const x = $('synergy-motion').value; gk.state.synergy_motion = x === '' ? null : Number(x); requestUpdate(); });
$('mu').addEventListener('change', () => { gk.state.force.mu = Number($('mu').value); requestUpdate(); });
// The drop-down sets one contact model for the whole grasp (a loaded scenario's
// per-contact models included).
$('contact-type').addEventListener('change', () => {
  gk.state.contact_type = $('contact-type').value;
  gk.state.grasp.forEach((c) => { delete c.type; });
  requestUpdate();
});
$('synergy-count').addEventListener('change', () => {
  const n = Number($('synergy-count').value);
  // Fold the synergy activations into the joints, then start the new set at 0.
  const q = gk.last ? gk.last.q.slice() : gk.state.q0;
  gk.state.q0 = q; gk.state.synergies = n; gk.state.z = new Array(n).fill(0);
  gk.info.joints.forEach((_, i) => setSlider(`joint-${i}`, q[i]));
  buildSynergySliders();
  requestUpdate();
});
$('object-shape').addEventListener('change', () => { gk.state.object.shape = $('object-shape').value; buildObjectSizes(); requestUpdate(); });

// ---------------------------------------------------------------- hand
async function loadHand(info, start) {
  gk.info = info;
  gk.state = structuredClone(start || info.state);
  gk.state.synergy_motion = null;
  $('hand-info').textContent = `${info.name}: ${info.nq} joints, ${info.fingers.length} fingers, ${info.length_unit}`;
  $('object-shape').value = gk.state.object.shape;
  $('contact-type').value = gk.state.contact_type;
  $('mu').value = gk.state.force.mu;
  buildSliders();
  await requestUpdate();
  setView('iso');
}

$('hand-select').addEventListener('change', async () => {
  const key = $('hand-select').value;
  // The scenario's hand comes back with the scenario's state (its grasp, synergies
  // and kept blocks), not the hand's default one.
  try { await loadHand(await api(`/api/hand?key=${encodeURIComponent(key)}`), key === 'scenario' ? gk.scenarioStart : undefined); } catch (e) { showError(e); }
});

async function upload(input, path) {
  const f = input.files[0];
  if (!f) return null;
  try {
    const out = await api(`${path}${path.includes('?') ? '&' : '?'}name=${encodeURIComponent(f.name)}`, f);
    showError(null);
    return out;
  } catch (e) {
    showError(e);
    return null;
  } finally {
    input.value = '';
  }
}

$('hand-upload').addEventListener('change', async () => {
  const info = await upload($('hand-upload'), '/api/upload/hand');
  if (!info) return;
  $('hand-select').add(new Option(`${info.name} (uploaded)`, info.key, true, true));
  await loadHand(info);
});

$('object-upload').addEventListener('change', async () => {
  const out = await upload($('object-upload'), '/api/upload/object');
  if (!out) return;
  gk.meshes[out.id] = out.mesh;
  const o = gk.state.object; o.shape = 'mesh'; o.mesh = out.id;
  $('object-shape').querySelector('option[value=mesh]').disabled = false;
  $('object-shape').value = 'mesh';
  buildObjectSizes();
  await requestUpdate();
});

// ---------------------------------------------------------------- contacts
$('close-all').addEventListener('click', async () => {
  try {
    const out = await api('/api/close', gk.state);
    gk.state.q0 = out.q0; gk.state.z = out.z;
    gk.info.joints.forEach((_, i) => setSlider(`joint-${i}`, out.q0[i]));
    gk.state.z.forEach((x, i) => setSlider(`syn-${i}`, x));
    status(`closed: ${out.contacts} contact(s)`);
    showError(null);
    await requestUpdate();
  } catch (e) { showError(e); }
});

$('grasp').addEventListener('click', async () => {
  try {
    const out = await api('/api/grasp', gk.state);
    gk.state.grasp = out.grasp;
    gk.state.kept = out.kept;
    showError(null);
    await requestUpdate();
  } catch (e) { showError(e); }
});

$('release').addEventListener('click', () => { gk.state.grasp = []; requestUpdate(); });

// ---------------------------------------------------------------- export
function download(blob, name) {
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob); a.download = name;
  document.body.appendChild(a); a.click(); a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 10000);
}
$('export-scenario').addEventListener('click', async () => {
  try { download(await api('/api/scenario', gk.state, { raw: true }), 'grasp.json'); showError(null); } catch (e) { showError(e); }
});
for (const [id, format] of [['export-svg', 'svg'], ['export-png', 'png']]) {
  $(id).addEventListener('click', async () => {
    try { download(await api(`/api/figure?format=${format}`, gk.state, { raw: true }), `grasp.${format}`); showError(null); } catch (e) { showError(e); }
  });
}

// ---------------------------------------------------------------- recordings
let recordingConfig = '';
$('recording-config').addEventListener('change', async () => {
  const out = await upload($('recording-config'), '/api/upload/config');
  if (!out) return;
  recordingConfig = out.id;
  $('recording-config-info').textContent = `config ${out.name}`;
});
$('recording-upload').addEventListener('change', async () => {
  const out = await upload($('recording-upload'), `/api/upload/recording?config=${encodeURIComponent(recordingConfig)}`);
  if (!out) return;
  gk.recording = out;
  const t = $('timeline');
  t.min = 0; t.max = out.frames - 1; t.value = 0; t.disabled = false;
  await showFrame(0);
  setView('iso');
});

let frameBusy = false; let frameWanted = null;
async function showFrame(i) {
  frameWanted = i;
  if (frameBusy) return;
  frameBusy = true;
  try {
    while (frameWanted !== null) {
      const k = frameWanted; frameWanted = null;
      const r = gk.recording;
      const f = await api(`/api/recording/frame?id=${encodeURIComponent(r.id)}&index=${k}`);
      f.recorded = true;
      gk.frame = f;
      rebuild(f); draw();
      const q = f.quality;
      $('recording-info').textContent = `${r.name} (${r.source}): frame ${k + 1}/${r.frames}, t = ${f.time_s.toFixed(3)} s, ${f.status}\n` +
        `${f.contacts.length} contacts, isotropy ${fmt(q.isotropy_index)}, ε ${fmt(q.ferrari_canny)}, friction margin ${fmt(q.friction_margin)}`;
    }
  } catch (e) { showError(e); } finally { frameBusy = false; }
}
$('timeline').addEventListener('input', () => showFrame(Number($('timeline').value)));

// ---------------------------------------------------------------- benchmark
// Moves synergy slider `index` through `n` values, waiting for each redraw:
// the round trip (request → answer), the redraw, and input → frame (ms).
gk.benchmark = async (n = 200, index = 0) => {
  // First the request alone (no redraw): the server and the connection.
  const fetchOnly = [];
  for (let i = 0; i < n; i++) {
    const t0 = performance.now();
    await api('/api/update', gk.state);
    fetchOnly.push(performance.now() - t0);
  }
  const t = gk.timings; for (const k of Object.keys(t)) t[k] = [];
  const r = $(`syn-${index}`) || $('joint-0');
  const base = Number(r.value);
  for (let i = 0; i < n; i++) {
    r.value = base + 0.05 * Math.sin(i / 7);
    r.dispatchEvent(new Event('input'));
    await gk.updateDone;
  }
  const stats = (a) => { const s = [...a].sort((x, y) => x - y); const q = (p) => s[Math.min(s.length - 1, Math.floor(p * s.length))]; return { n: s.length, median: q(0.5), p95: q(0.95) }; };
  return { fetch_only: stats(fetchOnly), ...Object.fromEntries(Object.entries(t).map(([k, a]) => [k, stats(a)])) };
};

// ---------------------------------------------------------------- start
async function start() {
  try {
    const hands = await api('/api/hands');
    for (const name of hands.builtin) $('hand-select').add(new Option(name, name));
    if (hands.start) {
      gk.scenarioStart = hands.start;
      const info = await api('/api/hand?key=scenario');
      $('hand-select').add(new Option(`${info.name} (scenario)`, 'scenario', true, true));
      await loadHand(info, hands.start);
    } else {
      $('hand-select').value = 'paradigmatic';
      await loadHand(await api('/api/hand?key=paradigmatic'));
    }
    resize();
    gk.ready = true;
  } catch (e) { showError(e); }
}
resize();
start();
