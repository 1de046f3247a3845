// tpslice pick: place touchpoints and wiring points on the model and save points.json.
// Picking is done here with three.js's raycaster, in the model file's own coordinates.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

const NAME = /^[\p{L}\p{N}][\p{L}\p{N}_ .\-]{0,39}$/u;  // as points.json names
const state = { points: [], moving: -1, wiring: 'single', model: null, conduits: null };
const $ = (id) => document.getElementById(id);

async function api(path, body) {
  const options = body === undefined ? {} : {
    method: 'POST', headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify(body) };
  const reply = await fetch(path, options);
  return reply.json();
}

// -- scene -----------------------------------------------------------------------------------
const view = $('view');
const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(1);
view.appendChild(renderer.domElement);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0xeef1f5);
scene.add(new THREE.HemisphereLight(0xffffff, 0x667788, 2.2));
const sun = new THREE.DirectionalLight(0xffffff, 1.6);
scene.add(sun);
const camera = new THREE.PerspectiveCamera(35, 1, 0.1, 10000);
camera.up.set(0, 0, 1);
const controls = new OrbitControls(camera, renderer.domElement);
const markers = new THREE.Group();
const routes = new THREE.Group();
scene.add(markers, routes);
let mesh = null;

function resize() {
  const { clientWidth: w, clientHeight: h } = view;
  renderer.setSize(w, h);
  camera.aspect = w / h;
  camera.updateProjectionMatrix();
  render();
}

function render() {
  sun.position.copy(camera.position);
  renderer.render(scene, camera);
}

function loadModel(data) {
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute('position', new THREE.Float32BufferAttribute(data.vertices, 3));
  geometry.setIndex(data.faces);
  geometry.computeVertexNormals();
  geometry.computeBoundingSphere();
  mesh = new THREE.Mesh(geometry, new THREE.MeshStandardMaterial(
    { color: 0xc9ccd2, roughness: 0.8, flatShading: true }));
  scene.add(mesh);
  const { center, radius } = geometry.boundingSphere;
  controls.target.copy(center);
  camera.position.copy(center).add(new THREE.Vector3(0.9, -1.6, 1.9).normalize()
    .multiplyScalar(radius * 3.2));
  camera.near = radius / 100;
  camera.far = radius * 100;
  controls.update();
}

// -- points ----------------------------------------------------------------------------------
function uniqueName(kind) {
  const stem = kind === 'wiring' ? 'wire' : 'tp';
  for (let i = 1; ; i++) {
    const name = `${stem}${i}`;
    if (!state.points.some((p) => p.name === name)) return name;
  }
}

function drawMarkers() {
  markers.clear();
  const radius = state.model.touchpoint_radius_mm;
  state.points.forEach((p, index) => {
    const at = new THREE.Vector3(...p.position);
    let object;
    if (p.kind === 'touchpoint') {
      object = new THREE.Mesh(new THREE.SphereGeometry(radius, 24, 12),
        new THREE.MeshStandardMaterial({ color: p.flagged ? 0xdd3333 : 0x2f6fdf,
          transparent: true, opacity: 0.45 }));
    } else {
      object = new THREE.Mesh(
        new THREE.CylinderGeometry(state.model.wiring_diameter_mm / 2,
          state.model.wiring_diameter_mm / 2, state.model.wiring_length_mm, 16),
        new THREE.MeshStandardMaterial({ color: 0xe08a1e }));
      const normal = new THREE.Vector3(...(p.normal || [0, 0, 1]));
      object.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), normal.normalize());
    }
    object.position.copy(at);
    object.userData.index = index;
    object.raycast = () => {};  // markers never block picking
    markers.add(object);
  });
  render();
}

function drawList(problems = []) {
  const list = $('points');
  list.replaceChildren();
  state.points.forEach((p, index) => {
    const item = document.createElement('li');
    item.dataset.index = index;
    const mine = problems.filter((text) => text.includes(`'${p.name}'`));
    p.flagged = mine.length > 0;
    if (p.flagged) item.classList.add('flagged');
    item.title = mine.join('\n');
    const number = document.createElement('span');
    number.className = 'number';
    number.textContent = String(index + 1);
    const kind = document.createElement('span');
    kind.className = 'kind';
    kind.textContent = p.kind === 'wiring' ? '⚡' : '●';
    const name = document.createElement('input');
    name.value = p.name;
    name.className = 'name';
    name.addEventListener('change', () => {
      if (!NAME.test(name.value)) {
        name.classList.add('bad');
        setStatus(`"${name.value}": use 1 to 40 letters, digits, spaces, dots, dashes, ` +
                  'underscores, starting with a letter or digit');
        return;
      }
      name.classList.remove('bad');
      setStatus('');
      p.name = name.value;
      changed();
    });
    const buttons = [['↑', 'up', () => move(index, -1)], ['↓', 'down', () => move(index, 1)],
                     ['✥', 'move', () => startMoving(index)], ['✕', 'delete', () => remove(index)]];
    item.append(number, kind, name);
    for (const [label, action, handler] of buttons) {
      const button = document.createElement('button');
      button.textContent = label;
      button.title = action;
      button.dataset.action = action;
      button.addEventListener('click', handler);
      item.append(button);
    }
    list.append(item);
  });
  const box = $('problems');
  box.replaceChildren(...problems.map((text) => {
    const line = document.createElement('p');
    line.textContent = text.replace(/^[^:]*: /, '');
    return line;
  }));
  drawMarkers();
}

function move(index, step) {
  const other = index + step;
  if (other < 0 || other >= state.points.length) return;
  [state.points[index], state.points[other]] = [state.points[other], state.points[index]];
  changed();
}

function remove(index) {
  state.points.splice(index, 1);
  changed();
}

function startMoving(index) {
  state.moving = index;
  $('moving').hidden = false;
}

let flagRequest = 0;
async function changed() {
  window.tpslice.settled = false;
  state.conduits = null;
  routes.clear();
  drawList(state.problems || []);
  const mine = ++flagRequest;
  const reply = await api('/api/flags', payload());
  if (mine !== flagRequest) return;
  state.problems = reply.problems;
  drawList(reply.problems);
  window.tpslice.settled = true;
}

function payload() {
  return { wiring: state.wiring,
           points: state.points.map(({ kind, name, position, normal }) =>
             ({ kind, name, position, normal })) };
}

function setStatus(text) { $('status').textContent = text; }

// -- picking ---------------------------------------------------------------------------------
const raycaster = new THREE.Raycaster();

function surfaceAt(clientX, clientY) {
  const box = renderer.domElement.getBoundingClientRect();
  const ndc = new THREE.Vector2(((clientX - box.left) / box.width) * 2 - 1,
                                -((clientY - box.top) / box.height) * 2 + 1);
  raycaster.setFromCamera(ndc, camera);
  const hit = raycaster.intersectObject(mesh, false)[0];
  if (!hit) return null;
  const normal = hit.face.normal.clone().transformDirection(mesh.matrixWorld).normalize();
  return { position: hit.point.toArray(), normal: normal.toArray() };
}

let down = null;
renderer.domElement.addEventListener('pointerdown', (event) => {
  down = { x: event.clientX, y: event.clientY, button: event.button };
});
renderer.domElement.addEventListener('pointerup', (event) => {
  if (!down || down.button !== 0 || Math.hypot(event.clientX - down.x,
                                               event.clientY - down.y) > 4) return;
  const hit = surfaceAt(event.clientX, event.clientY);
  down = null;
  if (!hit) return;
  window.tpslice.settled = false;
  if (state.moving >= 0) {
    Object.assign(state.points[state.moving], hit);
    state.moving = -1;
    $('moving').hidden = true;
  } else {
    const kind = event.shiftKey ? 'wiring' : 'touchpoint';
    state.points.push({ kind, name: uniqueName(kind), ...hit });
  }
  changed();
});
window.addEventListener('keydown', (event) => {
  if (event.key === 'Escape') { state.moving = -1; $('moving').hidden = true; }
});
controls.addEventListener('change', render);
window.addEventListener('resize', resize);

// -- buttons ---------------------------------------------------------------------------------
$('wiring').addEventListener('change', (event) => { state.wiring = event.target.value; changed(); });
$('check').addEventListener('click', async () => {
  setStatus('routing and designing…');
  const reply = await api('/api/check', payload());
  routes.clear();
  if (!reply.ok) {
    setStatus('check failed');
    drawList(reply.problems);
    return;
  }
  for (const conduit of reply.conduits) {
    const line = new THREE.Line(
      new THREE.BufferGeometry().setFromPoints(conduit.points.map((p) => new THREE.Vector3(...p))),
      new THREE.LineBasicMaterial({ color: conduit.kind === 'resistor' ? 0x118833 : 0xaa5500 }));
    routes.add(line);
  }
  render();
  setStatus(`routed ${reply.conduits.length} conduits; the design needs a ` +
            `${Math.round(reply.external_resistor_ohm / 1000)} kΩ resistor`);
});
$('save').addEventListener('click', async () => {
  setStatus('saving…');
  const reply = await api('/api/save', { ...payload(), preview: $('preview').checked });
  if (reply.ok) {
    setStatus(`saved ${reply.written.join(' and ')}`);
    window.tpslice.saved = reply.written;
  } else {
    setStatus('not saved');
    drawList(reply.problems);
  }
});
$('done').addEventListener('click', async () => {
  await api('/api/done', {});
  setStatus('done: you can close this page');
});

// -- start -----------------------------------------------------------------------------------
window.tpslice = {
  ready: false, settled: true, saved: null,
  // Where a point of the model appears on the page (client pixels), for tests and scripts.
  project(x, y, z) {
    const p = new THREE.Vector3(x, y, z).project(camera);
    const box = renderer.domElement.getBoundingClientRect();
    return { x: box.left + (p.x + 1) / 2 * box.width, y: box.top + (1 - p.y) / 2 * box.height };
  },
  points: () => state.points.map(({ kind, name, position }) => ({ kind, name, position })),
};

const [model, saved] = await Promise.all([api('/api/model'), api('/api/points')]);
state.model = model;
state.wiring = saved.wiring;
$('wiring').value = saved.wiring;
$('model-name').textContent = model.name;
state.points = saved.points;
loadModel(model);
resize();
await changed();
if (saved.problems.length) drawList(saved.problems);
window.tpslice.ready = true;
