"""What the figure captions' wrapping costs: ``python -m analysis figures`` on the published
results with the captions broken once by bisection (``analysis.figures.common._wrapped``,
what the analysis does) against matplotlib's ``wrap=True`` (what it did until 2026-12-24),
interleaved in one process, with a warm cache.

``bench_figures()`` returns the figures; ``python -m bench --figures`` prints them.
"""

from __future__ import annotations

import contextlib
import filecmp
import statistics
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _caption_wrap_true(fig, captions, name, text) -> None:
    """The caption as drawn before: matplotlib wraps it at every draw."""
    from analysis.figures.common import CAPTION_FONTSIZE

    fig.text(
        0.0, -0.01, text, ha="left", va="top", fontsize=CAPTION_FONTSIZE, color="0.25", wrap=True
    )
    if captions is not None:
        captions[name] = text


@contextlib.contextmanager
def _wrap_true():
    from analysis.figures import curves, forgetting, profiles

    modules = (curves, forgetting, profiles)
    before = [m._caption for m in modules]
    for m in modules:
        m._caption = _caption_wrap_true
    try:
        yield
    finally:
        for m, f in zip(modules, before, strict=True):
            m._caption = f


def bench_figures(repeats: int = 2, runs: Path | None = None) -> dict:
    """Median seconds over ``repeats`` interleaved builds of every figure from ``runs``
    (default: the published results), each way; which files differ between the two."""
    from analysis.__main__ import main as analysis_main

    runs = runs or ROOT / "analysis" / "results"
    times: dict[str, list[float]] = {"bisection": [], "wrap_true": []}
    with tempfile.TemporaryDirectory() as tmp:
        cache = Path(tmp) / "cache"

        def build(way: str) -> None:
            out = Path(tmp) / way
            args = ["figures", "--runs", str(runs), "--out", str(out), "--cache", str(cache)]
            patch = _wrap_true() if way == "wrap_true" else contextlib.nullcontext()
            with contextlib.redirect_stdout(None), patch:
                t0 = time.perf_counter()
                analysis_main(args)
                times[way].append(time.perf_counter() - t0)

        build("bisection")  # warms the cache (detection, loaded runs); not counted
        times["bisection"].clear()
        for _ in range(repeats):
            for way in ("bisection", "wrap_true"):
                build(way)
        a, b = Path(tmp) / "bisection", Path(tmp) / "wrap_true"
        names = sorted(p.name for p in a.iterdir())
        _, differ, _ = filecmp.cmpfiles(a, b, names, shallow=False)
    return {
        "repeats": repeats,
        "median_s": {k: statistics.median(v) for k, v in times.items()},
        "files": len(names),
        "differ": differ,
    }


def print_figures(r: dict) -> None:
    m = r["median_s"]
    print(
        f"figures (median of {r['repeats']}, s): captions wrapped by bisection "
        f"{m['bisection']:.1f}, by matplotlib's wrap=True {m['wrap_true']:.1f} "
        f"({m['wrap_true'] / m['bisection']:.2f}x); {len(r['differ'])} of {r['files']} files "
        f"differ: {', '.join(r['differ']) or 'none'}"
    )
