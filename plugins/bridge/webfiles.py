"""The page's files, served over plain HTTP on the bridge's own port.

The websockets library answers every request; one without ``Upgrade: websocket`` is
handed to ``StaticFiles.response`` from its ``process_request`` hook, which returns a
complete HTTP response, so one port and one event loop serve both the page and the
socket and no second server is needed. Only the files shipped in ``static/`` are served
(read once at start, looked up by exact path: no path from a request ever reaches the
file system), with a content security policy that lets the page load only its own
files and talk only to this socket.
"""

from __future__ import annotations

import email.utils
from pathlib import Path
from urllib.parse import urlsplit

from websockets.datastructures import Headers
from websockets.http11 import Request, Response

ROOT = Path(__file__).resolve().parent / "static"
TYPES = {
    ".html": "text/html; charset=utf-8",
    ".js": "text/javascript; charset=utf-8",
    ".css": "text/css; charset=utf-8",
    ".png": "image/png",
    ".md": "text/plain; charset=utf-8",
}
NAMED = {"LICENSE": "text/plain; charset=utf-8"}
POLICY = (
    "default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
    "connect-src 'self' ws: wss:; frame-ancestors 'none'; base-uri 'none'; form-action 'none'"
)


class StaticFiles:
    def __init__(self, root: Path = ROOT):
        self.files: dict[str, tuple[bytes, str]] = {}
        for path in sorted(root.rglob("*")):
            kind = TYPES.get(path.suffix) or NAMED.get(path.name)
            if path.is_file() and kind:
                self.files["/" + path.relative_to(root).as_posix()] = (path.read_bytes(), kind)
        if "/index.html" in self.files:
            self.files["/"] = self.files["/index.html"]

    def response(self, request: Request) -> Response:
        found = self.files.get(urlsplit(request.path).path)
        if found is None:
            return _response(404, "Not Found", b"not found\n", "text/plain; charset=utf-8")
        body, kind = found
        return _response(200, "OK", body, kind)


def _response(code: int, reason: str, body: bytes, kind: str) -> Response:
    headers = Headers(
        [
            ("Date", email.utils.formatdate(usegmt=True)),
            ("Connection", "close"),
            ("Content-Type", kind),
            ("Content-Length", str(len(body))),
            ("Cache-Control", "no-cache"),
            ("X-Content-Type-Options", "nosniff"),
            ("Referrer-Policy", "no-referrer"),
            ("Content-Security-Policy", POLICY),
        ]
    )
    return Response(code, reason, headers, body)
