"""The local web server of `dirax view`: the editing page, the shader as JSON, saving values.

The outermost layer of the editing page (the command is `dirax.cli.view`; what it serves comes
from `dirax.view.session`). Standard library only, bound to 127.0.0.1 and nothing else:

* ``GET /`` and ``GET /page.js``: the page (`page.html`, `page.js`, package data);
* ``GET /shader``: `ViewSession.shader_document` (GLSL ES 3.0 with parameter uniforms);
* ``GET /params``: the current values; ``POST /params``: new values, checked strictly
  (`dirax.view.values`) and saved to params.json, or HTTP 4xx with ``{"error": ...}``.

The browser sends nothing but parameter values, and the server evaluates nothing it is sent
(the edited ``animate`` function is compiled by the browser's WebGL only). Requests must name
this server in ``Host`` (no DNS rebinding), a POST must be ``application/json`` from the page's
own origin (no cross-site form posts), and bodies over `MAX_BODY` bytes are refused (413).
"""

from __future__ import annotations

import errno
import json
import socketserver
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources

from dirax.errors import DiraxError
from dirax.view.session import ViewSession
from dirax.view.values import RejectedValues

HOST = "127.0.0.1"
DEFAULT_PORT = 8765
MAX_BODY = 64 * 1024  # parameter values fit in a few kilobytes
_DRAIN = 1024 * 1024  # read (and drop) this much of a too large body before answering 413

_PAGE_CSP = (
    "default-src 'none'; script-src 'self'; style-src 'unsafe-inline'; connect-src 'self'; "
    "img-src 'self' data:; base-uri 'none'; form-action 'none'; frame-ancestors 'none'"
)


def _asset(name: str) -> bytes:
    return resources.files("dirax.view").joinpath(name).read_bytes()


class ViewServer(ThreadingHTTPServer):
    """A threading HTTP server on 127.0.0.1 holding one `ViewSession`."""

    daemon_threads = True

    def __init__(self, session: ViewSession, port: int = DEFAULT_PORT, log=None):
        self.session = session
        self.log = log  # a callable taking one line, or None for silence
        self.assets = {
            "/": ("text/html; charset=utf-8", _asset("page.html")),
            "/page.js": ("text/javascript; charset=utf-8", _asset("page.js")),
        }
        super().__init__((HOST, port), ViewHandler)

    def server_bind(self) -> None:  # no reverse DNS look-up of the host (HTTPServer's getfqdn)
        socketserver.TCPServer.server_bind(self)
        host, port = self.server_address[:2]
        self.server_name, self.server_port = str(host), int(port)

    @property
    def url(self) -> str:
        return f"http://{HOST}:{self.server_port}/"

    @property
    def origins(self) -> set[str]:
        return {f"http://{host}:{self.server_port}" for host in (HOST, "localhost")}


def make_server(session: ViewSession, port: int = DEFAULT_PORT, log=None) -> ViewServer:
    """A `ViewServer` listening on 127.0.0.1:`port` (0: a free port, see `.url`)."""
    if not 0 <= port <= 65535:
        raise DiraxError(f"--port: expected 0 to 65535, got {port}")
    try:
        return ViewServer(session, port, log)
    except OSError as error:
        if error.errno == errno.EADDRINUSE:
            raise DiraxError(
                f"port {port} on {HOST} is in use (another dirax view, or another program); "
                f"pick another with --port N, or --port 0 to take a free one"
            ) from None
        raise DiraxError(
            f"cannot listen on {HOST}:{port}: {error.strerror or error}; try --port 0"
        ) from None


class ViewHandler(BaseHTTPRequestHandler):
    """One request: GET the page, /shader or /params; POST /params."""

    server: ViewServer
    server_version = "dirax-view"
    timeout = 30  # seconds a connection may stall before it is dropped

    def log_message(self, format, *args) -> None:
        if self.server.log is not None:
            self.server.log(f"{self.address_string()} {format % args}")

    def _send(self, status: int, body: bytes, content_type: str, headers=()) -> None:
        self.send_response(status)
        self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.send_header("X-Content-Type-Options", "nosniff")
        self.send_header("Referrer-Policy", "no-referrer")
        for name, value in headers:
            self.send_header(name, value)
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(body)

    def _json(self, status: int, data, headers=()) -> None:
        body = json.dumps(data, allow_nan=False).encode("utf-8")
        self._send(status, body, "application/json; charset=utf-8", headers)

    def _error(self, status: int, message: str) -> None:
        self._json(status, {"error": message})

    def _host_ok(self) -> bool:
        host = self.headers.get("Host", "")
        if host in {o.removeprefix("http://") for o in self.server.origins}:
            return True
        self._error(403, f"this server answers requests for {self.server.url} only")
        return False

    def _path(self) -> str:
        return self.path.split("?", 1)[0].split("#", 1)[0]

    def do_GET(self) -> None:
        if not self._host_ok():
            return
        path = self._path()
        path = "/" if path == "/index.html" else path
        if path in self.server.assets:
            kind, body = self.server.assets[path]
            headers = [("Content-Security-Policy", _PAGE_CSP), ("X-Frame-Options", "DENY")]
            self._send(200, body, kind, headers)
        elif path == "/shader":
            self._json(200, self.server.session.shader_document())
        elif path == "/params":
            self._json(200, self.server.session.current())
        else:
            self._error(404, f"no such page {path[:80]!r}; the page is at /")

    def do_POST(self) -> None:
        if not self._host_ok():
            return
        if self._path() != "/params":
            self._error(404, "only /params takes a POST")
            return
        origin = self.headers.get("Origin")
        if origin is not None and origin not in self.server.origins:
            self._error(403, f"a POST from {origin[:80]!r} is refused; use the page itself")
            return
        kind = self.headers.get("Content-Type", "").split(";", 1)[0].strip().lower()
        if kind != "application/json":
            self._error(415, "send the values as JSON (Content-Type: application/json)")
            return
        try:
            length = int(self.headers.get("Content-Length", ""))
        except ValueError:
            self._error(411, "a POST needs a Content-Length header")
            return
        if length < 0:
            self._error(400, "a negative Content-Length")
            return
        if length > MAX_BODY:
            self.close_connection = True
            self.rfile.read(min(length, _DRAIN))
            self._json(
                413,
                {"error": f"the body has {length} bytes; at most {MAX_BODY} are accepted"},
                [("Connection", "close")],
            )
            return
        body = self.rfile.read(length)
        try:
            answer = self.server.session.save(body)
        except RejectedValues as error:
            self._error(error.status, str(error))
        except DiraxError as error:
            self._error(500, str(error))
        else:
            self._json(200, answer)
