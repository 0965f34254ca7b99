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
import io
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import urllib.parse
from pathlib import Path

import numpy as np
from chromium_cdp import CHROMIUM_FLAGS, Cdp, _stop, find_chromium
from rrd_serve import _FileServer, _http_ok, free_port, rrd_rows

__all__ = ["find_chromium", "panel_cells", "rrd_rows", "shoot"]

REPO = Path(__file__).resolve().parents[1]
SETTLE_MAX_S = 60.0  # a recording that plays (its cursor moving) never settles: shoot anyway
GRID = (4, 3)  # columns x rows of cells over the views, for the blank-panel check
TOP_BAR_PX, TIME_PANEL_PX = 44, 70  # viewer chrome left out of the grid (CSS pixels)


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
        page_url = _start_viewer(stack, tmp)
        file_url = f"http://127.0.0.1:{files.server_address[1]}/{rrd.name}"
        url = f"{page_url}?url={urllib.parse.quote(file_url, safe='')}&renderer=webgl"
        report["url"] = url
        cdp = _open_browser(stack, tmp, chromium, width, height)
        t0 = time.monotonic()
        cdp.call("Page.navigate", url=url)
        _wait_loaded(cdp, report, t0, t0 + timeout, verbose)
        report["bytes_served"] = files.bytes_sent
        shot = _settled_shot(cdp, settle, report)
        report["shot_s"] = round(time.monotonic() - t0, 1)
        _write_shot(shot, Path(out), report)
    return report


def _start_viewer(stack: contextlib.ExitStack, tmp: Path) -> str:
    """Start rerun's web viewer on 127.0.0.1 (stopped when ``stack`` closes); its page URL."""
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
    return page_url


def _open_browser(
    stack: contextlib.ExitStack, tmp: Path, chromium: str, width: int, height: int
) -> Cdp:
    """Headless Chromium with a fresh profile under ``tmp`` and a ``width`` x ``height`` page
    (closed when ``stack`` closes)."""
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
    return cdp


#: the viewer's active recording, base64 (empty when it has none yet)
_PROBE = (
    "(() => { try { const b = window._handle.save_recording(); let s = '';"
    " for (let i = 0; i < b.length; i += 32768)"
    " s += String.fromCharCode.apply(null, b.subarray(i, i + 32768));"
    " return btoa(s); } catch (e) { return ''; } })()"
)


def _wait_loaded(cdp: Cdp, report: dict, t0: float, deadline: float, verbose: bool) -> None:
    """Until ``deadline``: 1. the app is up, 2. its recording holds every row of the file."""
    file_rows = report["file_rows"]
    while time.monotonic() < deadline:
        if cdp.evaluate("!!(window._handle)"):
            break
        time.sleep(0.5)
    report["app_started_s"] = round(time.monotonic() - t0, 1)
    while time.monotonic() < deadline:
        data = base64.b64decode(cdp.evaluate(_PROBE, timeout=120) or "")
        rows = rrd_rows(data) if len(data) > 16 else 0
        report["viewer_rows"] = rows
        if verbose:
            print(f"  {time.monotonic() - t0:5.1f} s: {rows}/{file_rows} rows", file=sys.stderr)
        if rows >= file_rows:
            report["loaded"] = True
            break
        time.sleep(1.0)
    report["load_s"] = round(time.monotonic() - t0, 1)


def _settled_shot(cdp: Cdp, settle: float, report: dict) -> bytes:
    """3. the picture settles (plots drawn, layout done): two frames ``settle`` s apart agree,
    or ``SETTLE_MAX_S`` has passed; the last frame."""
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
    return shot


def _write_shot(shot: bytes, out: Path, report: dict) -> None:
    """Write the PNG and report which grid cells hold data."""
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_bytes(shot)
    report["png"] = str(out)
    cells = panel_cells(shot)
    report["cells"] = [[round(v, 4) for v in row] for row in cells]
    report["cells_with_data"] = sum(v > 0.002 for row in cells for v in row)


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
