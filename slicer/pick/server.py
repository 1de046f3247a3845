"""The ``tpslice pick`` server: the page, the model, and the points it edits.

Bound to 127.0.0.1 only. Every request must carry the session's random token, in the URL
(``?token=``) or in the cookie the first page load sets; others get 403, as do requests whose
Host is not this server (DNS rebinding). The page picks on the model in the browser (three.js
raycaster) in the model file's own coordinates; the server checks points with the same code
that reads points.json, runs the design-only stage for "check", and saves points.json v1
atomically.
"""

from __future__ import annotations

import json
import secrets
import tempfile
import threading
from dataclasses import dataclass, field
from http import HTTPStatus
from http.cookies import SimpleCookie
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs, urlsplit

import numpy as np

from tpslice.errors import InputError, TpsliceError
from tpslice.files import write_files_atomically
from tpslice.io.mesh import Model
from tpslice.io.points import (
    Points,
    Wiring,
    check_on_model,
    load_points_v1,
    points_document,
    points_from_document,
)
from tpslice.pick.vendor import vendor_file
from tpslice.profiles import Profile

#: Largest request body accepted, bytes.
MAX_BODY = 2_000_000
COOKIE = "tpslice_pick"
_STATIC = {"/": ("index.html", "text/html; charset=utf-8"),
           "/app.js": ("app.js", "text/javascript; charset=utf-8"),
           "/style.css": ("style.css", "text/css; charset=utf-8")}


@dataclass
class PickSession:
    """What one ``tpslice pick`` run edits."""

    model: Model
    model_path: Path
    output: Path
    wiring: Wiring
    printer: Profile
    trace: Profile
    board: Profile
    scale: float = 1.0  # ``--scale``: the points are in the file's coordinates times this
    token: str = field(default_factory=lambda: secrets.token_urlsafe(24))
    done: threading.Event = field(default_factory=threading.Event)

    # -- data the page asks for -----------------------------------------------------------
    def model_json(self) -> dict[str, Any]:
        """The mesh in the file's coordinates after ``--scale`` (what the points are in)."""
        back = np.linalg.inv(self.model.transform)
        vertices = self.model.mesh.vertices @ back[:3, :3].T + back[:3, 3]
        return {"name": self.model_path.name,
                "vertices": np.round(vertices, 5).ravel().tolist(),
                "faces": self.model.mesh.faces.ravel().tolist(),
                "touchpoint_radius_mm": self.printer["template.touchpoint_diameter_mm"] / 2,
                "wiring_diameter_mm": self.printer["template.wiring_diameter_mm"],
                "wiring_length_mm": self.printer["template.wiring_length_mm"]}

    def saved_points(self) -> dict[str, Any]:
        """The points of the output file when it exists (re-opening to edit)."""
        result: dict[str, Any] = {"wiring": self.wiring, "points": [], "path": str(self.output),
                                  "problems": []}
        if not self.output.is_file():
            return result
        try:
            points = load_points_v1(self.output)
        except InputError as err:
            result["problems"] = list(err.problems)
            return result
        result["wiring"] = points.wiring
        for kind, group in (("wiring", points.connections), ("touchpoint", points.touchpoints)):
            for p in group:
                result["points"].append({"kind": kind, "name": p.name,
                                         "position": list(p.position_mm),
                                         "normal": list(p.normal) if p.normal else None})
        return result

    def points_of(self, body: dict[str, Any]) -> Points:
        """The page's list as checked points (field by field, not yet against the model)."""
        wiring = body.get("wiring", self.wiring)
        items = body.get("points")
        if not isinstance(items, list):
            raise InputError("the page sent no list of points")
        document = {"version": 1, "wiring": wiring, "order": "given",
                    "connections": [], "touchpoints": []}
        for item in items:
            if not isinstance(item, dict):
                raise InputError("the page sent a point that is not an object")
            key = "connections" if item.get("kind") == "wiring" else "touchpoints"
            entry = {"name": item.get("name"), "position": item.get("position")}
            if key == "connections" and item.get("normal") is not None:
                entry["normal"] = item["normal"]
            document[key].append(entry)
        return points_from_document(document, self.output, wiring)

    def flags(self, body: dict[str, Any]) -> dict[str, Any]:
        """Problems of the points as placed: names, counts, overlaps, thin spots."""
        try:
            points = self.points_of(body)
            if points.touchpoints:
                check_on_model(points, self.model, self.printer)
        except InputError as err:
            return {"problems": list(err.problems)}
        return {"problems": []}

    def check(self, body: dict[str, Any]) -> dict[str, Any]:
        """Route and design (no G-code): the conduits as polylines in the points' frame."""
        from tpslice.pipeline import run_design

        try:
            points = self.points_of(body)
            with tempfile.TemporaryDirectory() as folder:
                path = Path(folder) / "points.json"
                path.write_text(json.dumps(points_document(points)))
                run = run_design(self.model_path, path, self.printer, self.trace, self.board,
                                 points.wiring, self.scale)
        except TpsliceError as err:
            return {"ok": False, "problems": [p.replace(str(self.output), "points")
                                              for p in err.problems]}
        back = np.linalg.inv(run.model.transform)
        conduits = [{"from": c.from_name, "to": c.to_name, "kind": c.kind,
                     "points": np.round(c.centreline_mm @ back[:3, :3].T + back[:3, 3],
                                        3).tolist()}
                    for c in run.template.conduits]
        return {"ok": True, "problems": [], "conduits": conduits,
                "external_resistor_ohm": run.design.external_resistor_ohm}

    def save(self, body: dict[str, Any]) -> dict[str, Any]:
        """Write points.json v1 (and, when asked, the preview PNG) atomically."""
        points = self.points_of(body)
        outputs: dict[Path, str | bytes] = {
            self.output: json.dumps(points_document(points), indent=2) + "\n"}
        written = [str(self.output)]
        if body.get("preview"):
            from tpslice.pipeline import run_design
            from tpslice.preview import preview_png

            with tempfile.TemporaryDirectory() as folder:
                path = Path(folder) / "points.json"
                path.write_text(outputs[self.output])
                run = run_design(self.model_path, path, self.printer, self.trace, self.board,
                                 points.wiring, self.scale)
            outputs[self.output.with_suffix(".png")] = preview_png(run.template, run.report)
            written.append(str(self.output.with_suffix(".png")))
        write_files_atomically(outputs)
        return {"ok": True, "written": written}


class _PickServer(ThreadingHTTPServer):
    """A threading HTTP server on 127.0.0.1 that knows the session it serves."""

    def __init__(self, session: PickSession, port: int) -> None:
        self.session = session
        super().__init__(("127.0.0.1", port), _Handler)


def make_server(session: PickSession, port: int = 0) -> ThreadingHTTPServer:
    """A server for ``session`` on 127.0.0.1 (``port`` 0: any free port)."""
    return _PickServer(session, port)


class _Handler(BaseHTTPRequestHandler):
    """Requests of one `_PickServer`: the page, its static files and the JSON API."""

    server_version = "tpslice-pick"
    server: _PickServer

    @property
    def session(self) -> PickSession:
        """The session this request belongs to."""
        return self.server.session

    def log_message(self, format: str, *args: Any) -> None:
        pass

    # -- access ---------------------------------------------------------------------
    def _allowed(self) -> bool:
        host = self.headers.get("Host", "")
        port_now = self.server.server_address[1]
        if host not in (f"127.0.0.1:{port_now}", f"localhost:{port_now}"):
            return False
        query = parse_qs(urlsplit(self.path).query)
        if secrets.compare_digest(query.get("token", [""])[0], self.session.token):
            return True
        cookie = SimpleCookie(self.headers.get("Cookie", ""))
        given = cookie[COOKIE].value if COOKIE in cookie else ""
        return secrets.compare_digest(given, self.session.token)

    def _refuse(self) -> None:
        self._send(HTTPStatus.FORBIDDEN, b"forbidden: open the URL tpslice pick printed "
                   b"(it carries this session's token)\n", "text/plain; charset=utf-8")

    def _send(self, status: HTTPStatus, data: bytes, kind: str,
              extra: dict[str, str] | None = None) -> None:
        self.send_response(status)
        self.send_header("Content-Type", kind)
        self.send_header("Content-Length", str(len(data)))
        self.send_header("Cache-Control", "no-store")
        for key, value in (extra or {}).items():
            self.send_header(key, value)
        self.end_headers()
        self.wfile.write(data)

    def _json(self, data: Any, status: HTTPStatus = HTTPStatus.OK) -> None:
        self._send(status, json.dumps(data).encode(), "application/json")

    # -- methods --------------------------------------------------------------------
    def do_GET(self) -> None:
        if not self._allowed():
            self._refuse()
            return
        path = urlsplit(self.path).path
        if path in _STATIC:
            name, kind = _STATIC[path]
            text = resources.files("tpslice.pick").joinpath("static", name).read_bytes()
            cookie = f"{COOKIE}={self.session.token}; HttpOnly; SameSite=Strict; Path=/"
            self._send(HTTPStatus.OK, text, kind, {"Set-Cookie": cookie})
        elif path.startswith("/vendor/"):
            local, remote = vendor_file(path)
            if local is not None:
                self._send(HTTPStatus.OK, local.read_bytes(),
                           "text/javascript; charset=utf-8")
            elif remote:
                self.send_response(HTTPStatus.FOUND)
                self.send_header("Location", remote)
                self.send_header("Content-Length", "0")
                self.end_headers()
            else:
                self._send(HTTPStatus.NOT_FOUND, b"not found\n", "text/plain")
        elif path == "/api/model":
            self._json(self.session.model_json())
        elif path == "/api/points":
            self._json(self.session.saved_points())
        else:
            self._send(HTTPStatus.NOT_FOUND, b"not found\n", "text/plain")

    def do_POST(self) -> None:
        if not self._allowed():
            self._refuse()
            return
        length = int(self.headers.get("Content-Length") or 0)
        if length > MAX_BODY:
            self._json({"ok": False, "problems": ["request too large"]},
                       HTTPStatus.REQUEST_ENTITY_TOO_LARGE)
            return
        try:
            body = json.loads(self.rfile.read(length) or b"{}")
            if not isinstance(body, dict):
                raise ValueError("not an object")
        except ValueError as err:
            self._json({"ok": False, "problems": [f"bad request: {err}"]},
                       HTTPStatus.BAD_REQUEST)
            return
        path = urlsplit(self.path).path
        try:
            if path == "/api/flags":
                self._json(self.session.flags(body))
            elif path == "/api/check":
                self._json(self.session.check(body))
            elif path == "/api/save":
                self._json(self.session.save(body))
            elif path == "/api/done":
                self._json({"ok": True})
                self.session.done.set()
            else:
                self._send(HTTPStatus.NOT_FOUND, b"not found\n", "text/plain")
        except TpsliceError as err:
            self._json({"ok": False, "problems": list(err.problems)},
                       HTTPStatus.UNPROCESSABLE_ENTITY)


def serve(session: PickSession, port: int = 0, ready=None) -> None:
    """Serve until the page says it is done (or KeyboardInterrupt).

    ``ready(url)`` is called once the server listens.
    """
    server = make_server(session, port)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        if ready:
            ready(f"http://127.0.0.1:{server.server_address[1]}/?token={session.token}")
        while not session.done.wait(0.2):
            pass
    finally:
        server.shutdown()
        server.server_close()
