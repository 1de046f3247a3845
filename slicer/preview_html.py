"""The design as a 3D page: the model translucent, each conduit, and the planned traces.

`preview_html` writes one self-contained HTML file (``--preview out.html``): the model, one
tube per conduit in its own colour, a ball per touchpoint and wiring point, and, when the
print was planned, each resistor's trace levels and vias as the nozzle draws them. Hovering
names what is under the pointer: a conduit's ends, kind, target and planned resistance, a
touchpoint's predicted delay. three.js is inlined from a local npm installation when there is
one (`tpslice.pick.vendor`), else loaded from the CDN at the pinned version.
"""

from __future__ import annotations

import base64
import json
from typing import Any

import numpy as np

from tpslice.electrical.e24 import format_ohm
from tpslice.pick.vendor import CDN, local_three
from tpslice.planning.resistor.trace import ResistorTrace
from tpslice.routing.template import CircuitTemplate

_PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
            "#7f7f7f", "#bcbd22", "#17becf")


def preview_html(template: CircuitTemplate, report: dict[str, Any] | None = None,
                 traces: tuple[ResistorTrace, ...] = ()) -> str:
    """The page (see the module docstring); deterministic for the same inputs.

    Parameters
    ----------
    template
        The routed circuit, printer mm.
    report
        The design report, for values and delays (None: names only).
    traces
        The resistors as planned, in series order (empty: no toolpaths drawn).
    """
    data = {"mesh": _mesh(template), "conduits": _conduits(template, report, traces),
            "points": _points(template, report)}
    page = _PAGE.replace("/*IMPORTS*/", json.dumps(_imports()))
    # Labels are the only text; none holds "</" that could end the script early.
    return page.replace("/*DATA*/", json.dumps(data, separators=(",", ":"), ensure_ascii=False))


def _mesh(template: CircuitTemplate) -> dict[str, Any]:
    mesh = template.model.mesh
    return {"vertices": np.round(np.asarray(mesh.vertices, float), 3).ravel().tolist(),
            "faces": np.asarray(mesh.faces, int).ravel().tolist()}


def _conduits(template: CircuitTemplate, report: dict[str, Any] | None,
              traces: tuple[ResistorTrace, ...]) -> list[dict[str, Any]]:
    entries = report["conduits"] if report else [None] * len(template.conduits)
    planned = {(t.from_name, t.to_name): t for t in traces}
    found = []
    for k, (conduit, entry) in enumerate(zip(template.conduits, entries, strict=True)):
        label = f"{conduit.from_name} → {conduit.to_name}: {conduit.kind}"
        if entry is not None:
            label += f", target {format_ohm(entry['target_ohm'])}"
            if entry.get("planned_ohm") is not None and conduit.kind == "resistor":
                label += f", planned {format_ohm(entry['planned_ohm'])}"
        trace = planned.get((conduit.from_name, conduit.to_name))
        found.append({"label": label, "colour": _PALETTE[k % len(_PALETTE)],
                      "centreline": np.round(conduit.centreline_mm, 3).tolist(),
                      "paths": _toolpaths(trace) if trace is not None else []})
    return found


def _toolpaths(trace: ResistorTrace) -> list[list[list[float]]]:
    """Each level's polyline at its middle height and each via as a vertical segment."""
    h = trace.layer_height_mm
    paths = []
    for level in trace.levels:
        z = (level.bottom_layer + trace.trace_layers / 2) * h
        paths.append([[round(float(x), 3), round(float(y), 3), round(z, 3)]
                      for x, y in level.points_mm])
    for via in trace.vias:
        x, y = np.mean(via.points_mm, axis=0)
        paths.append([[round(float(x), 3), round(float(y), 3), round(layer * h + h / 2, 3)]
                      for layer in (via.layers[0], via.layers[-1])])
    return paths


def _points(template: CircuitTemplate, report: dict[str, Any] | None) -> list[dict[str, Any]]:
    delays = {t["name"]: t["predicted_delay_us"] for t in report["touchpoints"]} if report \
        else {}
    found = []
    for point in template.touchpoints:
        label = point.name + (f": predicted delay {delays[point.name]:.1f} µs"
                              if point.name in delays else "")
        found.append({"label": label, "at": np.round(point.position_mm, 3).tolist(),
                      "colour": "#2ca02c"})
    for point in template.connections:
        found.append({"label": f"{point.name}: wiring point",
                      "at": np.round(point.position_mm, 3).tolist(), "colour": "#d62728"})
    return found


def _imports() -> dict[str, str]:
    """The import map: three.js and its orbit controls inlined when installed locally."""
    folder = local_three()
    if folder is None:
        return {"three": f"{CDN}/build/three.module.min.js",
                "three/addons/": f"{CDN}/examples/jsm/"}
    def inline(path: str) -> str:
        encoded = base64.b64encode((folder / path).read_bytes()).decode("ascii")
        return f"data:text/javascript;base64,{encoded}"
    return {"three": inline("build/three.module.min.js"),
            "three/addons/controls/OrbitControls.js":
                inline("examples/jsm/controls/OrbitControls.js")}


_PAGE = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>tpslice design</title>
<style>html,body{margin:0;height:100%;background:#202024;color:#eee;font:13px sans-serif}
#tip{position:fixed;pointer-events:none;background:#000c;padding:4px 8px;border-radius:4px;
display:none}#legend{position:fixed;left:8px;top:8px;background:#0008;padding:6px 10px}
#legend div{margin:2px 0}</style>
<script type="importmap">{"imports": /*IMPORTS*/}</script></head>
<body><div id="legend"></div><div id="tip"></div>
<script type="module">
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
const data = /*DATA*/;
const scene = new THREE.Scene();
const camera = new THREE.PerspectiveCamera(40, innerWidth / innerHeight, 0.1, 5000);
camera.up.set(0, 0, 1);
const renderer = new THREE.WebGLRenderer({antialias: true, preserveDrawingBuffer: true});
renderer.setSize(innerWidth, innerHeight);
document.body.appendChild(renderer.domElement);
scene.add(new THREE.AmbientLight(0xffffff, 0.6));
const sun = new THREE.DirectionalLight(0xffffff, 1.2); sun.position.set(-1, -2, 3);
scene.add(sun);
const geometry = new THREE.BufferGeometry();
geometry.setAttribute('position', new THREE.Float32BufferAttribute(data.mesh.vertices, 3));
geometry.setIndex(data.mesh.faces); geometry.computeVertexNormals();
const model = new THREE.Mesh(geometry, new THREE.MeshLambertMaterial(
  {color: 0xdddddd, transparent: true, opacity: 0.22, depthWrite: false,
   side: THREE.DoubleSide}));
scene.add(model);
const hoverable = [];
const legend = document.getElementById('legend');
for (const conduit of data.conduits) {
  const points = conduit.centreline.map(p => new THREE.Vector3(...p));
  const curve = new THREE.CatmullRomCurve3(points, false, 'centripetal');
  const tube = new THREE.Mesh(new THREE.TubeGeometry(curve, Math.max(8, points.length * 4),
    0.6, 8), new THREE.MeshLambertMaterial({color: conduit.colour}));
  tube.userData.label = conduit.label; tube.name = 'conduit';
  scene.add(tube); hoverable.push(tube);
  for (const path of conduit.paths) {
    const line = new THREE.Line(new THREE.BufferGeometry().setFromPoints(
      path.map(p => new THREE.Vector3(...p))), new THREE.LineBasicMaterial({color: 0xffa040}));
    scene.add(line);
  }
  const row = document.createElement('div');
  row.innerHTML = `<span style="color:${conduit.colour}">&#9632;</span> ` + conduit.label;
  legend.appendChild(row);
}
for (const point of data.points) {
  const ball = new THREE.Mesh(new THREE.SphereGeometry(1.5, 16, 12),
    new THREE.MeshLambertMaterial({color: point.colour}));
  ball.position.set(...point.at); ball.userData.label = point.label;
  scene.add(ball); hoverable.push(ball);
}
const box = new THREE.Box3().setFromObject(model);
const centre = box.getCenter(new THREE.Vector3()), size = box.getSize(new THREE.Vector3());
const reach = Math.max(size.x, size.y, size.z);
camera.position.copy(centre).add(new THREE.Vector3(-0.9, -1.4, 1.0).multiplyScalar(reach));
const controls = new OrbitControls(camera, renderer.domElement);
controls.target.copy(centre); controls.update();
const tip = document.getElementById('tip');
const ray = new THREE.Raycaster(), mouse = new THREE.Vector2();
renderer.domElement.addEventListener('pointermove', event => {
  mouse.set(event.clientX / innerWidth * 2 - 1, -event.clientY / innerHeight * 2 + 1);
  ray.setFromCamera(mouse, camera);
  const hit = ray.intersectObjects(hoverable)[0];
  tip.style.display = hit ? 'block' : 'none';
  if (hit) { tip.textContent = hit.object.userData.label;
    tip.style.left = event.clientX + 12 + 'px'; tip.style.top = event.clientY + 12 + 'px'; }
});
addEventListener('resize', () => { camera.aspect = innerWidth / innerHeight;
  camera.updateProjectionMatrix(); renderer.setSize(innerWidth, innerHeight); });
renderer.setAnimationLoop(() => renderer.render(scene, camera));
window.tpslicePreview = {conduits: scene.children.filter(o => o.name === 'conduit').length,
  toolpaths: data.conduits.reduce((n, c) => n + c.paths.length, 0), ready: true};
</script></body></html>
"""
