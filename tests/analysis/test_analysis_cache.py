"""Nothing in the analysis runs code from a run directory or a cache (issue 16): parsed runs are
cached as plain data (a JSON index and arrays, loaded with allow_pickle=False), and a pickle
planted where the cache lives is never unpickled."""

from __future__ import annotations

import json
import pickle
import re
import shutil
from pathlib import Path

import numpy as np

from analysis.load import load_runs, parse_run

REPO = Path(__file__).resolve().parents[2]
RUNS = REPO / "tests" / "fixtures" / "runs"
RUN = "table1_navigation/smoke/navigation_type2/naive/seed0"


class _Payload:
    """Unpickling this creates ``marker``: proof that the pickle ran."""

    def __init__(self, marker: Path):
        self.marker = str(marker)

    def __reduce__(self):
        return (Path.touch, (Path(self.marker),))


def _plant(path: Path, marker: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(pickle.dumps({"entries": _Payload(marker)}))


def test_a_planted_pickle_in_the_cache_is_not_loaded_and_runs_no_code(tmp_path):
    from analysis.cache import CACHE_NAME, CACHE_VERSION

    shutil.copytree(RUNS / RUN, tmp_path / "runs" / RUN)
    cache = tmp_path / "runs" / ".cache"  # where `analysis export` keeps it: inside the tree
    marker = tmp_path / "ran"
    _plant(marker.with_name("probe"), marker)  # the payload works when unpickled ...
    pickle.loads((tmp_path / "probe").read_bytes())
    assert marker.exists()
    marker.unlink()
    # ... but not here: the old cache names and the new one, each holding a pickle
    names = ["runs-v3.pickle", f"runs-v{CACHE_VERSION}.pickle", CACHE_NAME]
    for name in names:
        _plant(cache / name, marker)
    rs = load_runs(tmp_path / "runs", cache_dir=cache)
    assert not marker.exists()
    assert list(rs.runs["path"]) == [RUN] and not rs.broken
    fresh = load_runs(tmp_path / "runs")
    assert rs.runs.equals(fresh.runs)
    # the planted file under the current name was replaced by a plain-data cache
    with np.load(cache / CACHE_NAME, allow_pickle=False) as z:
        assert "index" in z.files
    again = load_runs(tmp_path / "runs", cache_dir=cache)
    assert again.runs.equals(fresh.runs) and not marker.exists()


def test_the_plain_data_cache_gives_back_the_very_records(tmp_path):
    from dataclasses import fields

    from analysis.cache import CACHE_NAME, RunCache

    cache = tmp_path / "cache"
    first = load_runs(RUNS, cache_dir=cache)
    assert (cache / CACHE_NAME).exists() and not list(cache.glob("*.pickle"))
    back = RunCache(cache)
    assert len(back.entries) >= 50
    for rec in first.records:
        d = (RUNS / rec.path).resolve()
        _, cached = back.entries[str(d)]
        fresh = parse_run(d, rec.path)
        for f in fields(fresh):
            a, b = getattr(cached, f.name), getattr(fresh, f.name)
            if isinstance(b, np.ndarray):
                assert a.dtype == b.dtype and a.shape == b.shape, (rec.path, f.name)
                assert np.array_equal(a, b, equal_nan=True), (rec.path, f.name)
            elif f.name != "path":  # NaN != NaN: compare as JSON text
                assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True), (
                    rec.path,
                    f.name,
                )
    again = load_runs(RUNS, cache_dir=cache)
    assert again.runs.equals(first.runs)


def test_a_damaged_cache_is_rebuilt(tmp_path):
    from analysis.cache import CACHE_NAME

    shutil.copytree(RUNS / RUN, tmp_path / "runs" / RUN)
    cache = tmp_path / "cache"
    first = load_runs(tmp_path / "runs", cache_dir=cache)
    data = (cache / CACHE_NAME).read_bytes()
    (cache / CACHE_NAME).write_bytes(data[: len(data) // 2])
    assert load_runs(tmp_path / "runs", cache_dir=cache).runs.equals(first.runs)


def test_a_planted_pickle_as_cached_features_is_not_loaded(tmp_path):
    from analysis.select import _cached_features

    marker = tmp_path / "ran"
    f = tmp_path / "features-navigation_type1-t1-s0-x.npz"
    _plant(f, marker)
    assert _cached_features(f) is None and not marker.exists()
    np.savez(f, features=np.ones((3, 2)), labels=np.arange(3))
    got = _cached_features(f)
    assert got is not None and got.features.shape == (3, 2)


def test_no_analysis_module_unpickles_anything():
    """No pickle, no torch.load, no allow_pickle=True anywhere in the analysis package."""
    banned = re.compile(
        r"^\s*(import pickle|from pickle)|pickle\.loads?\(|torch\.load\(|"
        r"allow_pickle\s*=\s*True|np\.load\((?![^)]*allow_pickle=False)",
        re.MULTILINE,
    )
    hits = [
        (p.name, m.group(0))
        for p in sorted((REPO / "analysis").glob("*.py"))
        for m in banned.finditer(p.read_text())
    ]
    assert hits == []
