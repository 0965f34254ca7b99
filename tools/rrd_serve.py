"""The ``.rrd`` side of tools/viewer_shot.py: its rows (read with rerun's reader), a local
HTTP server for it with the CORS header rerun's web viewer needs, and the ports and probes
around them."""

from __future__ import annotations

import http.server
import socket
import tempfile
import urllib.parse
import urllib.request
import warnings
from pathlib import Path


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def rrd_rows(data_or_path: bytes | Path) -> int:
    """Rows of the recording (not its blueprint) in an ``.rrd``, read with rerun's reader."""
    from rerun.chunk import RrdReader

    with tempfile.TemporaryDirectory() as tmp:
        if isinstance(data_or_path, bytes):
            path = Path(tmp) / "r.rrd"
            path.write_bytes(data_or_path)
        else:
            path = Path(data_or_path)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a killed run's file has no footer
            try:
                return sum(
                    c.num_rows
                    for c in RrdReader(path).stream()
                    if not c.entity_path.startswith("/__properties")
                )
            except ValueError:  # no recording in it (yet)
                return 0


class _FileServer(http.server.ThreadingHTTPServer):
    daemon_threads = True

    def __init__(self, path: Path):
        self.path = path
        self.bytes_sent = 0
        super().__init__(("127.0.0.1", 0), _FileHandler)


class _FileHandler(http.server.BaseHTTPRequestHandler):
    server: _FileServer

    def log_message(self, *args):  # quiet
        pass

    def _headers(self, code: int, length: int = 0) -> None:
        self.send_response(code)
        self.send_header("Access-Control-Allow-Origin", "*")
        self.send_header("Access-Control-Allow-Headers", "*")
        self.send_header("Content-Type", "application/octet-stream")
        self.send_header("Content-Length", str(length))
        self.end_headers()

    def do_OPTIONS(self):  # noqa: N802 - the CORS preflight
        self._headers(204)

    def do_GET(self):  # noqa: N802
        if urllib.parse.urlparse(self.path).path.lstrip("/") != self.server.path.name:
            self._headers(404)
            return
        data = self.server.path.read_bytes()
        self._headers(200, len(data))
        self.wfile.write(data)
        self.server.bytes_sent += len(data)


def _http_ok(url: str) -> bool:
    try:
        with urllib.request.urlopen(url, timeout=2) as r:
            return r.status == 200
    except OSError:
        return False
