"""A screenshot of a recording in rerun's own web viewer, as a user's browser shows it.

    .venv/bin/python tools/viewer_shot.py RUN_DIR_OR_RRD [-o shot.png] [--size 1920x1200]
    make viewer-shot RUN=<run dir or .rrd> [OUT=shot.png]

Everything stays on 127.0.0.1: the ``.rrd`` is served by a small HTTP server of this script
(with the CORS header the viewer needs), rerun's bundled web viewer by ``rerun --serve-web``, and
headless Chromium (Debian ``chromium``, software WebGL) opens
``http://127.0.0.1:<viewer>/?url=<the file>&renderer=webgl``, driven through the DevTools
protocol on a pipe (no debugging port).

"Loaded" means: the viewer's active recording, read back from the page
(``window._handle.save_recording()``), holds as many rows as the file, and the picture has not
changed between two frames ``--settle`` seconds apart (or a minute has passed: a recording
that plays from its start never stands still). Then the screenshot is written and one
JSON line reports what was seen: rows in the file and in the viewer, load time, and per cell of
a 4 x 3 grid over the views whether it holds coloured (data) pixels. Exit status 0 when the
recording loaded in time, 1 otherwise (the screenshot is written all the same).
"""

from __future__ import annotations

import argparse
import base64
import contextlib
import functools
import http.server
import io
import json
import os
import select
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.parse
import urllib.request
import warnings
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
CHROMIUM_FLAGS = [
    "--headless=new",
    "--no-sandbox",
    "--no-first-run",
    "--no-default-browser-check",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-default-apps",
    "--disable-extensions",
    "--mute-audio",
    "--hide-scrollbars",
    # software WebGL: no GPU on these machines
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--ignore-gpu-blocklist",
]
SETTLE_MAX_S = 60.0  # a recording that plays (its cursor moving) never settles: shoot anyway
GRID = (4, 3)  # columns x rows of cells over the views, for the blank-panel check
TOP_BAR_PX, TIME_PANEL_PX = 44, 70  # viewer chrome left out of the grid (CSS pixels)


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


class Cdp:
    """The DevTools protocol over Chromium's ``--remote-debugging-pipe`` (fd 3: commands in,
    fd 4: replies and events out, NUL-terminated JSON; no port, no websocket library), attached
    to one page; one call at a time."""

    def __init__(self, chromium: str, args: list[str], stderr):
        to_chrome_r, self._w = os.pipe()
        self._r, from_chrome_w = os.pipe()

        def fds():  # in the child, before exec: the pipe ends at fds 3 and 4
            os.dup2(to_chrome_r, 3)
            os.dup2(from_chrome_w, 4)

        self.proc = subprocess.Popen(
            [chromium, *args, "--remote-debugging-pipe"],
            stdout=subprocess.DEVNULL,
            stderr=stderr,
            close_fds=False,
            preexec_fn=fds,
        )
        os.close(to_chrome_r)
        os.close(from_chrome_w)
        self._buf = b""
        self._id = 0
        self.session = None
        target = self.call("Target.createTarget", url="about:blank")["targetId"]
        self.session = self.call("Target.attachToTarget", targetId=target, flatten=True)[
            "sessionId"
        ]

    def _recv(self, deadline: float) -> dict:
        while b"\0" not in self._buf:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self._r], [], [], left)[0]:
                raise TimeoutError("no answer from chromium")
            chunk = os.read(self._r, 1 << 20)
            if not chunk:
                raise RuntimeError("chromium closed the DevTools pipe")
            self._buf += chunk
        msg, self._buf = self._buf.split(b"\0", 1)
        return json.loads(msg)

    def call(self, method: str, timeout: float = 60.0, **params):
        self._id += 1
        msg = {"id": self._id, "method": method, "params": params}
        if self.session:
            msg["sessionId"] = self.session
        os.write(self._w, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while True:
            reply = self._recv(deadline)
            if reply.get("id") == self._id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})

    def evaluate(self, expr: str, timeout: float = 60.0):
        r = self.call(
            "Runtime.evaluate",
            timeout=timeout,
            expression=expr,
            returnByValue=True,
            awaitPromise=True,
        )
        if "exceptionDetails" in r:
            raise RuntimeError(r["exceptionDetails"].get("text", "exception"))
        return r["result"].get("value")

    def screenshot(self) -> bytes:
        return base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"])

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self.call("Browser.close", timeout=5)
        for fd in (self._r, self._w):
            with contextlib.suppress(OSError):
                os.close(fd)
        _stop(self.proc)


def _image(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)


def panel_cells(png: bytes, scale: float = 1.0) -> list[list[float]]:
    """Per cell of the grid over the views (rows of columns): the fraction of its pixels that
    are coloured (saturated and not dark), which plot lines, points, bars and images are and the
    viewer's grey chrome and empty panels are not."""
    img = _image(png)
    h, w, _ = img.shape
    top, bottom = int(TOP_BAR_PX * scale), h - int(TIME_PANEL_PX * scale)
    mx, mn = img.max(axis=2), img.min(axis=2)
    coloured = (mx - mn > 60) & (mx > 90)
    cols, rows = GRID
    ys = np.linspace(top, bottom, rows + 1).astype(int)
    xs = np.linspace(0, w, cols + 1).astype(int)
    return [
        [float(coloured[ys[r] : ys[r + 1], xs[c] : xs[c + 1]].mean()) for c in range(cols)]
        for r in range(rows)
    ]


def _changed(a: bytes, b: bytes) -> float:
    """Fraction of pixels that differ between two screenshots."""
    x, y = _image(a), _image(b)
    return 1.0 if x.shape != y.shape else float((np.abs(x - y).max(axis=2) > 8).mean())


def find_chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome", "chrome"):
        if p := shutil.which(name):
            return p
    return None


def _rerun_cli() -> str:
    exe = Path(sys.executable).with_name("rerun")
    return str(exe) if exe.exists() else (shutil.which("rerun") or "rerun")


def _wait_for(fn, timeout: float, what: str, every: float = 0.2):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        v = fn()
        if v:
            return v
        time.sleep(every)
    raise TimeoutError(f"no {what} within {timeout:.0f} s")


def shoot(
    rrd: Path,
    out: Path,
    *,
    width: int = 1920,
    height: int = 1200,
    timeout: float = 240.0,
    settle: float = 3.0,
    verbose: bool = False,
) -> dict:
    """Open ``rrd`` in the web viewer in headless Chromium, wait for it to load, write ``out``
    (PNG); returns the report (see the module docstring)."""
    chromium = find_chromium()
    if chromium is None:
        raise RuntimeError("no chromium on PATH (Debian: apt-get install chromium)")
    rrd = Path(rrd).resolve()
    file_rows = rrd_rows(rrd)
    report: dict = {
        "rrd": str(rrd),
        "rrd_bytes": rrd.stat().st_size,
        "file_rows": file_rows,
        "viewer_rows": 0,
        "loaded": False,
        "size": f"{width}x{height}",
    }
    with contextlib.ExitStack() as stack:
        tmp = Path(stack.enter_context(tempfile.TemporaryDirectory()))
        files = _FileServer(rrd)
        threading.Thread(target=files.serve_forever, daemon=True).start()
        stack.callback(files.shutdown)
        web_port, grpc_port = free_port(), free_port()
        viewer = subprocess.Popen(
            [
                _rerun_cli(),
                "--serve-web",
                "--bind",
                "127.0.0.1",
                "--port",
                str(grpc_port),
                "--web-viewer-port",
                str(web_port),
                "--hide-welcome-screen",
            ],
            stdout=subprocess.DEVNULL,
            stderr=open(tmp / "rerun.log", "w"),
            env={**os.environ, "RERUN_ANALYTICS": "off"},
        )
        stack.callback(_stop, viewer)
        page_url = f"http://127.0.0.1:{web_port}/"
        _wait_for(lambda: _http_ok(page_url), 60, "web viewer on " + page_url, every=0.3)
        file_url = f"http://127.0.0.1:{files.server_address[1]}/{rrd.name}"
        url = f"{page_url}?url={urllib.parse.quote(file_url, safe='')}&renderer=webgl"
        report["url"] = url
        err = open(tmp / "chromium.log", "w")
        stack.callback(err.close)
        cdp = Cdp(
            chromium,
            [
                *CHROMIUM_FLAGS,
                f"--user-data-dir={tmp / 'profile'}",
                f"--window-size={width},{height}",
            ],
            err,
        )
        stack.callback(cdp.close)
        cdp.call(
            "Emulation.setDeviceMetricsOverride",
            width=width,
            height=height,
            deviceScaleFactor=1,
            mobile=False,
        )
        t0 = time.monotonic()
        cdp.call("Page.navigate", url=url)
        deadline = t0 + timeout
        # 1. the app is up, 2. its recording holds every row of the file
        while time.monotonic() < deadline:
            if cdp.evaluate("!!(window._handle)"):
                break
            time.sleep(0.5)
        report["app_started_s"] = round(time.monotonic() - t0, 1)
        probe = (
            "(() => { try { const b = window._handle.save_recording(); let s = '';"
            " for (let i = 0; i < b.length; i += 32768)"
            " s += String.fromCharCode.apply(null, b.subarray(i, i + 32768));"
            " return btoa(s); } catch (e) { return ''; } })()"
        )
        while time.monotonic() < deadline:
            data = base64.b64decode(cdp.evaluate(probe, timeout=120) or "")
            rows = rrd_rows(data) if len(data) > 16 else 0
            report["viewer_rows"] = rows
            if verbose:
                print(f"  {time.monotonic() - t0:5.1f} s: {rows}/{file_rows} rows", file=sys.stderr)
            if rows >= file_rows:
                report["loaded"] = True
                break
            time.sleep(1.0)
        report["load_s"] = round(time.monotonic() - t0, 1)
        report["bytes_served"] = files.bytes_sent
        # 3. the picture settles (plots drawn, layout done)
        shot = cdp.screenshot()
        settle_until = time.monotonic() + SETTLE_MAX_S
        report["settled"] = False
        while time.monotonic() < settle_until:
            time.sleep(settle)
            nxt = cdp.screenshot()
            if _changed(shot, nxt) < 0.002:
                shot, report["settled"] = nxt, True
                break
            shot = nxt
        report["shot_s"] = round(time.monotonic() - t0, 1)
        out = Path(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_bytes(shot)
        report["png"] = str(out)
        cells = panel_cells(shot)
        report["cells"] = [[round(v, 4) for v in row] for row in cells]
        report["cells_with_data"] = sum(v > 0.002 for row in cells for v in row)
    return report


def _stop(p: subprocess.Popen) -> None:
    if p.poll() is None:
        p.terminate()
        try:
            p.wait(10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def _http_ok(url: str) -> bool:
    try:
        with urllib.request.urlopen(url, timeout=2) as r:
            return r.status == 200
    except OSError:
        return False


@functools.cache
def _target(arg: str) -> Path:
    p = Path(arg)
    if p.is_dir():
        for name in ("run.rrd", "compare.rrd"):
            if (p / name).exists():
                return p / name
        raise SystemExit(f"{p}: holds neither run.rrd nor compare.rrd")
    if not p.exists():
        raise SystemExit(f"{p}: no such file")
    return p


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="tools/viewer_shot.py",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("target", help="a run directory (its run.rrd), or an .rrd file")
    ap.add_argument("-o", "--out", default=None, help="PNG to write (default: <rrd>.png)")
    ap.add_argument("--size", default="1920x1200", help="viewport WxH (default 1920x1200)")
    ap.add_argument("--timeout", type=float, default=240.0, help="seconds to wait for the load")
    ap.add_argument(
        "--settle",
        type=float,
        default=3.0,
        help="seconds between the frames compared to decide the picture settled",
    )
    ap.add_argument("-v", "--verbose", action="store_true", help="print the load progress")
    a = ap.parse_args(argv)
    rrd = _target(a.target)
    w, h = (int(v) for v in a.size.lower().split("x"))
    out = Path(a.out) if a.out else rrd.with_suffix(".png")
    report = shoot(
        rrd, out, width=w, height=h, timeout=a.timeout, settle=a.settle, verbose=a.verbose
    )
    print(json.dumps(report))
    return 0 if report["loaded"] else 1


if __name__ == "__main__":
    sys.exit(main())
