// Tipiano's viewer: one piece's keys and hands, played back from the data embedded in the page.
// Piano frame (metres, X front–back, Y along the keyboard, Z up) drawn in three.js's Y-up frame
// as (x, z, −y), as in the glTF export. The page keeps its state in #tipiano-state (JSON) for
// the tests and anyone scripting it; `#t=12.5` opens it at that time. `window.tipianoViewer`
// lets a page that holds this one in a frame (`annot serve`) seek, step and play a stretch.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

const data = JSON.parse(document.getElementById('tipiano-data').textContent);
const frameS = data.frame_s;
const MISSING = -32768;
// The first motion's hands blue and orange, the second's green and magenta (as the glTF's).
const HAND_COLOURS = [[0x1f5ad9, 0xe6731a], [0x26a640, 0xbf2699]];
const LIT = { left: 0x6fa8ff, right: 0xffb061, none: 0x9be39b };
const BESIDE = 0.5;

const stage = document.getElementById('stage');
const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio);
stage.appendChild(renderer.domElement);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0x20232a);
scene.add(new THREE.HemisphereLight(0xffffff, 0x404050, 2.2));
const sun = new THREE.DirectionalLight(0xffffff, 1.5);
sun.position.set(-1, 2, 1);
scene.add(sun);

const toScene = (x, y, z) => new THREE.Vector3(x, z, -y);

// The keyboard: which way is the front (where the white keys reach past the black ones).
const whites = data.keys.filter((k) => !k.black);
const blacks = data.keys.filter((k) => k.black);
const span = (keys, i) => [Math.min(...keys.map((k) => k.x[i])), Math.max(...keys.map((k) => k.x[i]))];
const frontIsLow = span(blacks, 0)[0] > span(whites, 0)[0];
const front = frontIsLow ? span(whites, 0)[0] : span(whites, 1)[1];
const yMid = (data.keys[0].y[0] + data.keys[87].y[1]) / 2;

// Keys lit by the hand that plays them (fingering code 1–5 left, 6–10 right, 0 none).
const handOf = (code) => (code === 0 ? 'none' : code <= 5 ? 'left' : 'right');
const sounding = data.notes.map(([key, on, off, code]) => ({ key, on, off, code }));
sounding.sort((a, b) => a.on - b.on);
const longest = sounding.reduce((m, n) => Math.max(m, n.off - n.on), 0);

function keyboard(offsetX) {
  const group = new THREE.Group();
  const meshes = data.keys.map((k) => {
    const height = k.black ? k.top + 0.01 : 0.02;
    const geometry = new THREE.BoxGeometry(k.x[1] - k.x[0], height, k.y[1] - k.y[0]);
    const material = new THREE.MeshLambertMaterial({ color: k.black ? 0x111111 : 0xeeeeea });
    const mesh = new THREE.Mesh(geometry, material);
    const centre = toScene((k.x[0] + k.x[1]) / 2 + offsetX, (k.y[0] + k.y[1]) / 2, k.top - height / 2);
    mesh.position.copy(centre);
    mesh.userData = { rest: centre.y, base: material.color.getHex(), key: k };
    group.add(mesh);
    return mesh;
  });
  scene.add(group);
  return meshes;
}

// A motion's hands: a sphere per joint (instanced), a line per bone.
function hands(motion, index) {
  const present = motion.joints;
  const slot = new Map(present.map((j, i) => [j, i]));
  const parent = (j) => (j === 0 ? null : j % 4 === 1 ? 0 : j - 1);
  const bones = present.filter((j) => parent(j) !== null && slot.has(parent(j))).map((j) => [slot.get(parent(j)), slot.get(j)]);
  const out = [];
  for (const [h, side] of ['left', 'right'].entries()) {
    const colour = HAND_COLOURS[index % 2][h];
    const joints = new THREE.InstancedMesh(new THREE.SphereGeometry(0.005, 12, 8), new THREE.MeshLambertMaterial({ color: colour }), present.length);
    const lines = new THREE.BufferGeometry();
    lines.setAttribute('position', new THREE.BufferAttribute(new Float32Array(bones.length * 6), 3));
    const bonesMesh = new THREE.LineSegments(lines, new THREE.LineBasicMaterial({ color: colour }));
    scene.add(joints, bonesMesh);
    out.push({ side, joints, bonesMesh, bones, hand: h });
  }
  return out;
}

const motions = data.motions.map((m, index) => {
  // A plain loop: Uint8Array.from with a function takes seconds on a long piece's millions.
  const text = atob(m.data);
  const bytes = new Uint8Array(text.length);
  for (let i = 0; i < text.length; i++) bytes[i] = text.charCodeAt(i);
  const values = new Int16Array(bytes.buffer);
  return { ...m, index, values, hands: hands(m, index) };
});
const frames = Math.max(...motions.map((m) => m.frames), Math.ceil(data.duration_s / frameS));

let layout = 'side';
function place() {
  motions.forEach((m, i) => {
    m.offsetX = layout === 'side' ? i * BESIDE * (frontIsLow ? 1 : -1) : 0;
  });
  keyboards.forEach((g) => scene.remove(g));
  keyboards.length = 0;
  const count = layout === 'side' ? motions.length : 1;
  for (let i = 0; i < count; i++) {
    const keys = keyboard(motions[i].offsetX);
    keyboards.push(keys[0].parent);
    keySets[i] = keys;
  }
  keySets.length = count;
}
const keyboards = [];
const keySets = [];

// The camera in front of the keyboard's middle, above it, looking at the keys.
const camera = new THREE.PerspectiveCamera(40, 1, 0.01, 20);
const target = toScene(front + (frontIsLow ? 0.08 : -0.08), yMid, 0);
camera.position.copy(toScene(front + (frontIsLow ? -0.75 : 0.75), yMid, 0.65));
const controls = new OrbitControls(camera, renderer.domElement);
controls.target.copy(target);
controls.update();

function resize() {
  const w = stage.clientWidth, h = stage.clientHeight;
  renderer.setSize(w, h, false);
  renderer.domElement.style.width = w + 'px';
  renderer.domElement.style.height = h + 'px';
  camera.aspect = w / Math.max(h, 1);
  camera.updateProjectionMatrix();
}

// A joint of a motion at a frame, piano frame, or the last position it had (null if none yet).
function jointAt(m, frame, hand, slotIndex) {
  const n = m.joints.length;
  const f = Math.min(frame, m.frames - 1);
  for (let t = f; t >= 0; t--) {
    const at = ((t * 2 + hand) * n + slotIndex) * 3;
    if (m.values[at] !== MISSING) {
      return [m.values[at] * m.scale, m.values[at + 1] * m.scale, m.values[at + 2] * m.scale];
    }
  }
  return null;
}

const labels = document.getElementById('labels');
const labelPool = [];
const matrix = new THREE.Matrix4();
let current = 0;

function activeNotes(t) {
  const out = [];
  // Notes start in order: every sounding one started within the longest note before t.
  let lo = 0, hi = sounding.length;
  while (lo < hi) { const mid = (lo + hi) >> 1; if (sounding[mid].on <= t) lo = mid + 1; else hi = mid; }
  for (let i = lo - 1; i >= 0 && sounding[i].on >= t - longest; i--) {
    if (sounding[i].off > t) out.push(sounding[i]);
  }
  return out;
}

function render() {
  const t = current * frameS;
  const active = activeNotes(t);
  const litBy = new Map(active.map((n) => [n.key, n.code]));
  for (const keys of keySets) {
    for (const mesh of keys) {
      const k = mesh.userData.key;
      const code = litBy.get(k.index);
      mesh.position.y = mesh.userData.rest - (code === undefined ? 0 : k.travel);
      mesh.material.color.setHex(code === undefined ? mesh.userData.base : LIT[handOf(code)]);
    }
  }
  for (const m of motions) {
    for (const hand of m.hands) {
      const points = m.joints.map((_, s) => jointAt(m, current, hand.hand, s));
      points.forEach((p, s) => {
        const v = p ? toScene(p[0] + m.offsetX, p[1], p[2]) : new THREE.Vector3(0, -10, 0);
        matrix.makeTranslation(v.x, v.y, v.z);
        hand.joints.setMatrixAt(s, matrix);
      });
      hand.joints.instanceMatrix.needsUpdate = true;
      const position = hand.bonesMesh.geometry.attributes.position;
      hand.bones.forEach(([a, b], i) => {
        for (const [end, s] of [[0, a], [1, b]]) {
          const p = points[s] || [0, 0, -10];
          const v = toScene(p[0] + m.offsetX, p[1], p[2]);
          position.setXYZ(2 * i + end, v.x, v.y, v.z);
        }
      });
      position.needsUpdate = true;
      hand.bonesMesh.geometry.computeBoundingSphere();
      hand.points = points;
    }
  }
  renderer.render(scene, camera);
  // Finger numbers over the first motion's pressing fingertips.
  const first = motions[0];
  let used = 0;
  const w = stage.clientWidth, h = stage.clientHeight;
  for (const n of active) {
    if (n.code === 0 || !first) continue;
    const hand = n.code <= 5 ? 0 : 1;
    const finger = (n.code - 1) % 5 + 1;
    const s = first.joints.indexOf(4 * finger);
    const p = s >= 0 ? first.hands[hand].points[s] : null;
    if (!p) continue;
    const v = toScene(p[0] + first.offsetX, p[1], p[2] + 0.012).project(camera);
    if (!labelPool[used]) { const d = document.createElement('div'); d.className = 'finger'; labels.appendChild(d); labelPool.push(d); }
    const label = labelPool[used++];
    label.hidden = false;
    label.textContent = String(finger);
    label.style.left = ((v.x + 1) / 2 * w) + 'px';
    label.style.top = ((1 - v.y) / 2 * h) + 'px';
  }
  for (let i = used; i < labelPool.length; i++) labelPool[i].hidden = true;
  // Marked fingers (`&mark=8:proposed,7:runner-up`), a tag over each fingertip.
  marks.forEach((mk, i) => {
    const hand = mk.code <= 5 ? 0 : 1;
    const s = first ? first.joints.indexOf(4 * ((mk.code - 1) % 5 + 1)) : -1;
    const p = s >= 0 ? first.hands[hand].points[s] : null;
    mk.el.hidden = !p;
    if (!p) return;
    const v = toScene(p[0] + first.offsetX, p[1], p[2] - 0.004).project(camera);
    mk.el.style.left = ((v.x + 1) / 2 * w) + 'px';
    mk.el.style.top = ((1 - v.y) / 2 * h) + 'px';
    mk.el.style.transform = `translate(-50%, ${i === 0 ? 20 : 40}%)`;
  });
  document.getElementById('readout').textContent = `t = ${t.toFixed(2)} s · frame ${current} / ${frames - 1}`;
  document.getElementById('scrub').value = String(current);
  const names = active.map((n) => data.keys[n.key].name).sort();
  document.getElementById('tipiano-state').textContent = JSON.stringify({
    ready: true, frame: current, time_s: t, keys: keySets.reduce((a, k) => a + k.length, 0),
    joints: motions.map((m) => m.hands.reduce((a, hh) => a + hh.joints.count, 0)),
    lit: [...new Set(names)], fingers: used, layout, flags: flags.length,
  });
}

let playing = false, speed = 1, startWall = 0, startFrame = 0;
let stopFrame = null;
function tick(now) {
  if (playing) {
    const f = startFrame + Math.floor((now - startWall) / 1000 * speed / frameS);
    const last = stopFrame === null ? frames - 1 : Math.min(stopFrame, frames - 1);
    current = Math.min(f, last);
    if (current === last) { setPlaying(false); stopFrame = null; }
    render();
  }
  requestAnimationFrame(tick);
}
function setPlaying(on) {
  playing = on;
  startWall = performance.now();
  startFrame = current;
  document.getElementById('play').textContent = on ? 'Pause' : 'Play';
}
function seekSeconds(seconds) {
  current = Math.max(0, Math.min(frames - 1, Math.round(seconds / frameS)));
  startWall = performance.now();
  startFrame = current;
  render();
}
// `#t=12.5` opens at 12.5 s; `&layout=overlay` (or `side`) lays two motions so.
function fromHash() {
  const l = /(?:^|[#&])layout=(side|overlay)/.exec(location.hash);
  if (l && motions.length > 1 && l[1] !== layout) {
    layout = l[1];
    document.getElementById('layout').value = layout;
    place();
  }
  const m = /(?:^|[#&])t=([0-9.]+)/.exec(location.hash);
  if (m) seekSeconds(parseFloat(m[1]));
  // `&look=x,y,z` (piano metres): the camera close on that point, from the front and above,
  // near enough that a hand there fills the view.
  const lk = /(?:^|[#&])look=(-?[0-9.]+),(-?[0-9.]+),(-?[0-9.]+)/.exec(location.hash);
  if (lk) {
    const [x, y, z] = lk.slice(1, 4).map(parseFloat);
    controls.target.copy(toScene(x, y, z));
    camera.position.copy(toScene(x + (frontIsLow ? -0.24 : 0.24), y, z + 0.2));
    controls.update();
  }
  const mk = /(?:^|[#&])mark=([0-9:,A-Za-z-]+)/.exec(location.hash);
  marks.forEach((old) => old.el.remove());
  marks.length = 0;
  for (const [i, part] of (mk ? mk[1].split(',') : []).entries()) {
    const [code, name] = part.split(':');
    const el = document.createElement('div');
    el.className = 'mark';
    el.style.background = i === 0 ? '#2e7d32' : '#ef6c00';
    el.textContent = name || '';
    labels.appendChild(el);
    marks.push({ code: parseInt(code, 10), el });
  }
  render();
}
const marks = [];
window.tipianoViewer = {
  seek: (seconds) => { setPlaying(false); seekSeconds(seconds); },
  step: (n) => { setPlaying(false); current = Math.max(0, Math.min(frames - 1, current + n)); render(); },
  play: (from, to) => { seekSeconds(from); stopFrame = Math.round(to / frameS); setPlaying(true); },
  playing: () => playing,
};

document.getElementById('play').onclick = () => setPlaying(!playing);
const scrub = document.getElementById('scrub');
scrub.max = String(frames - 1);
scrub.oninput = () => { current = parseInt(scrub.value, 10); startFrame = current; startWall = performance.now(); render(); };
// The moments `metrics validity` flags, as red ticks over the time bar: a click (or N, P for
// the next and previous) jumps there.
const flags = data.motions.flatMap((m) => m.flags.map((f) => ({ ...f, label: m.label })))
  .sort((a, b) => a.time_s - b.time_s);
const flagBox = document.getElementById('flags');
for (const f of flags) {
  const tick = document.createElement('button');
  tick.type = 'button';
  tick.style.left = (100 * Math.min(1, f.time_s / (frameS * Math.max(1, frames - 1)))) + '%';
  tick.title = `${f.time_s.toFixed(2)} s · ${f.label}: ${f.what}`;
  tick.onclick = () => { setPlaying(false); seekSeconds(f.time_s); };
  flagBox.appendChild(tick);
}
function jumpFlag(step) {
  const t = current * frameS;
  const next = step > 0 ? flags.find((f) => f.time_s > t + frameS / 2)
    : [...flags].reverse().find((f) => f.time_s < t - frameS / 2);
  if (next) { setPlaying(false); seekSeconds(next.time_s); }
}
document.getElementById('speed').onchange = (e) => { speed = parseFloat(e.target.value); startFrame = current; startWall = performance.now(); };
const layoutSelect = document.getElementById('layout');
layoutSelect.hidden = motions.length < 2;
layoutSelect.onchange = (e) => { layout = e.target.value; place(); render(); };
window.addEventListener('hashchange', fromHash);
window.addEventListener('resize', () => { resize(); render(); });
document.addEventListener('keydown', (e) => {
  if (e.code === 'Space') { e.preventDefault(); setPlaying(!playing); }
  if (e.code === 'KeyN') jumpFlag(1);
  if (e.code === 'KeyP') jumpFlag(-1);
});
controls.addEventListener('change', () => { if (!playing) render(); });
document.getElementById('legend').innerHTML = `<b>${data.piece}</b><br>` + motions.map((m) =>
  ['left', 'right'].map((side, h) => `<span class="swatch" style="background:#${HAND_COLOURS[m.index % 2][h].toString(16).padStart(6, '0')}"></span>`).join('') +
  ` ${m.label.replace(/[<&]/g, '')}`).join('<br>') +
  (flags.length ? `<br><span class="swatch" style="background:#ff5252"></span> ${flags.length} moments flagged by validity: red ticks (click; N, P)` : '');

data.keys.forEach((k, i) => { k.index = i; });
place();
resize();
fromHash();
render();
requestAnimationFrame(tick);
