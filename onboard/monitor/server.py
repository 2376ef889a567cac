"""The monitor's web server: the page (plain HTML, JS and CSS from
onboard/monitor/static, no build step, nothing from the network) and its JSON.

    GET  /                 the page
    GET  /api/view[?t=S]   the picture now (live) or at run time S (replay)
    POST /api/command      {"command": ..., "to": "all" | [ids], "shape", "gains_file"} -> {"id"}
"""
from __future__ import annotations

import json
import threading
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from urllib.parse import parse_qs, urlparse

STATIC = {"/": ("index.html", "text/html; charset=utf-8"),
          "/index.html": ("index.html", "text/html; charset=utf-8"),
          "/monitor.js": ("monitor.js", "text/javascript; charset=utf-8"),
          "/monitor.css": ("monitor.css", "text/css; charset=utf-8")}
MAX_BODY_BYTES = 4096


def _static(name: str) -> bytes:
    return resources.files("onboard.monitor").joinpath("static", name).read_bytes()


def make_handler(source):
    class Handler(BaseHTTPRequestHandler):
        server_version = "scarab-monitor"

        def log_message(self, format, *args):     # no line per request on the console
            pass

        def _send(self, status: int, body: bytes, content_type: str) -> None:
            self.send_response(status)
            self.send_header("Content-Type", content_type)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.wfile.write(body)

        def _json(self, status: int, value) -> None:
            self._send(status, json.dumps(value, allow_nan=False).encode(), "application/json")

        def do_GET(self):
            url = urlparse(self.path)
            if url.path in STATIC:
                name, content_type = STATIC[url.path]
                self._send(HTTPStatus.OK, _static(name), content_type)
            elif url.path == "/api/view":
                t = parse_qs(url.query).get("t")
                try:
                    at = None if not t else float(t[0])
                except ValueError:
                    self._json(HTTPStatus.BAD_REQUEST, {"error": f"t: expected seconds, got {t[0]!r}"})
                    return
                self._json(HTTPStatus.OK, source.view(at))
            else:
                self._json(HTTPStatus.NOT_FOUND, {"error": f"no {url.path}"})

        def do_POST(self):
            if urlparse(self.path).path != "/api/command":
                self._json(HTTPStatus.NOT_FOUND, {"error": f"no {self.path}"})
                return
            length = int(self.headers.get("Content-Length") or 0)
            if not 0 < length <= MAX_BODY_BYTES:
                self._json(HTTPStatus.BAD_REQUEST, {"error": "expected a JSON body"})
                return
            try:
                body = json.loads(self.rfile.read(length))
                if not isinstance(body, dict):
                    raise ValueError("expected a JSON object")
                self._json(HTTPStatus.OK, source.command(body))
            except PermissionError as exc:
                self._json(HTTPStatus.CONFLICT, {"error": str(exc)})
            except ValueError as exc:
                self._json(HTTPStatus.BAD_REQUEST, {"error": str(exc)})

    return Handler


class MonitorServer:
    def __init__(self, source, host: str, port: int):
        self.source = source
        self.httpd = ThreadingHTTPServer((host, port), make_handler(source))
        self.httpd.daemon_threads = True
        self.thread = threading.Thread(target=self.httpd.serve_forever, name="monitor-http", daemon=True)

    @property
    def address(self) -> tuple[str, int]:
        return self.httpd.server_address[:2]

    def start(self) -> None:
        self.thread.start()

    def close(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()
