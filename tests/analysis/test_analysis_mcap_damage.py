"""Damage in the middle of a metrics.mcap (a flipped byte, a bad sector) loses only the chunk it
touches: the reader (dacorl.tracking.reader.recover_mcap, the platform's one MCAP reader)
resumes at the next intact record, and the analysis and ``python -m dacorl.tracking.check`` use
everything after the damage (issue 16, group 10). Before, everything after it was dropped as a
"truncated" tail."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from mcap.records import Channel, Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk

from analysis.load import load_runs
from dacorl.tracking.check import check_run
from dacorl.tracking.reader import recover_mcap

REPO = Path(__file__).resolve().parents[2]
RUN = REPO / "tests/fixtures/runs/table1_navigation/smoke/navigation_type1/dacorl/seed0"
MCAP = RUN / "metrics.mcap"


def _records(path: Path) -> list[tuple[int, int, object, int]]:
    """(start, end, record, messages in it) of every top-level record, by mcap's own reader."""
    out, start = [], 8
    with open(path, "rb") as f:
        for r in StreamReader(f, emit_chunks=True).records:
            n = sum(isinstance(x, Message) for x in breakup_chunk(r)) if isinstance(r, Chunk) else 0
            out.append((start, f.tell(), r, n))
            start = f.tell()
    return out


def _chunks() -> list[tuple[int, int, int]]:
    return [(a, b, n) for a, b, r, n in _records(MCAP) if isinstance(r, Chunk)]


def _by_chunk() -> list[list[tuple[str, dict]]]:
    """Per chunk, its messages as (topic, record)."""
    topics, out = {}, []
    for _, _, r, _ in _records(MCAP):
        if isinstance(r, Chunk):
            msgs = []
            for x in breakup_chunk(r):
                if isinstance(x, Channel):
                    topics[x.id] = x.topic
                elif isinstance(x, Message):
                    msgs.append((topics[x.channel_id], json.loads(x.data)))
            out.append(msgs)
    return out


def _expected(lost: int) -> str:
    """What the file holds by topic without chunk ``lost``, as JSON text (NaN compares)."""
    out: dict[str, list] = {}
    for i, msgs in enumerate(_by_chunk()):
        for t, r in msgs if i != lost else ():
            out.setdefault(t, []).append(r)
    return json.dumps(out, sort_keys=True)


def _flip(data: bytes, *at: int) -> bytes:
    b = bytearray(data)
    for i in at:
        b[i] ^= 0xFF
    return bytes(b)


def test_a_flipped_byte_in_a_chunk_loses_that_chunk_only(tmp_path):
    data = MCAP.read_bytes()
    full = recover_mcap(MCAP)
    chunks = _chunks()
    assert len(chunks) >= 5 and full.complete
    for k, (a, b, n) in enumerate(chunks):
        f = tmp_path / f"flip{k}.mcap"
        f.write_bytes(_flip(data, (a + b) // 2))  # inside the compressed messages
        m = recover_mcap(f)
        assert json.dumps(m.topics, sort_keys=True) == _expected(k), k
        assert m.num_messages == full.num_messages - n
        assert not m.complete and m.footer and m.damaged == [(a, b, m.damaged[0][2])]
        assert "CRCValidationError" in m.damaged[0][2]
        assert m.error.startswith("damaged: ") and "EndOfFile" not in m.error
        assert m.describe().startswith(f"{f.name}: damaged; recovered {m.num_messages} ")
        assert m.metadata == full.metadata


def test_a_flipped_length_or_opcode_loses_no_other_chunk(tmp_path):
    """A record's framing damaged (its opcode or its length) sends a sequential reader astray;
    reading resumes at the next intact record, here the following chunk."""
    data = MCAP.read_bytes()
    full = recover_mcap(MCAP)
    recs = _records(MCAP)
    for start, _, r, n in recs[1:-1]:
        for at in (start, start + 1):  # the opcode, the length's low byte
            f = tmp_path / "x.mcap"
            f.write_bytes(_flip(data, at))
            m = recover_mcap(f)
            assert m.num_messages >= full.num_messages - n, (type(r).__name__, at)
            for t, got in m.topics.items():  # never a record that was not written
                assert all(x in full.topics[t] for x in got)


def test_every_flipped_byte_costs_at_most_its_own_chunk(tmp_path):
    data = MCAP.read_bytes()
    full = recover_mcap(MCAP)
    owner = {i: n for a, b, _, n in _records(MCAP) for i in range(a, b)}
    f = tmp_path / "x.mcap"
    for at in range(0, len(data), 7):
        f.write_bytes(_flip(data, at))
        m = recover_mcap(f)  # never raises
        assert m.num_messages >= full.num_messages - owner.get(at, 0), at
        for t, got in m.topics.items():
            it = iter(full.topics[t])
            assert all(any(x == y for y in it) for x in got), at  # in order, none invented


def test_damage_in_the_first_chunk_takes_the_channels_from_the_summary(tmp_path):
    """The first chunk holds every channel definition; the summary section repeats them."""
    a, b, n = _chunks()[0]
    f = tmp_path / "x.mcap"
    f.write_bytes(_flip(MCAP.read_bytes(), (a + b) // 2))
    m = recover_mcap(f)
    assert m.num_messages == recover_mcap(MCAP).num_messages - n and m.orphans == 0


def test_damage_and_a_cut_tail(tmp_path):
    """Damaged in the middle and cut short: what lies between is recovered, the cut described
    as before."""
    chunks = _chunks()
    (a1, b1, n1), (a3, b3, _) = chunks[1], chunks[3]
    f = tmp_path / "x.mcap"
    f.write_bytes(_flip(MCAP.read_bytes(), (a1 + b1) // 2)[: (a3 + b3) // 2])
    m = recover_mcap(f)
    before = sum(n for _, b, n in chunks if b <= a3)
    assert m.num_messages == before - n1 and not m.footer and m.tail_error == "EndOfFile"
    assert m.describe().startswith("x.mcap: damaged and truncated; ")
    assert "footer missing" in m.describe()


def test_a_flipped_magic_loses_nothing(tmp_path):
    f = tmp_path / "x.mcap"
    f.write_bytes(_flip(MCAP.read_bytes(), 3))
    m = recover_mcap(f)
    assert m.num_messages == recover_mcap(MCAP).num_messages and m.damaged[0][:2] == (0, 8)


def test_the_analysis_and_the_check_use_what_follows_the_damage(tmp_path):
    run = tmp_path / "runs" / "run"
    shutil.copytree(RUN, run)
    a, b, n = _chunks()[1]
    (run / "metrics.mcap").write_bytes(_flip(MCAP.read_bytes(), (a + b) // 2))
    row = load_runs(tmp_path / "runs").runs.iloc[0]
    whole = load_runs(RUN.parent).runs.set_index("path").loc[RUN.name]
    trains = [sum(t == "/train" for t, _ in msgs) for msgs in _by_chunk()]
    # every iteration after the damaged chunk is kept (before: only those before it)
    assert row["iterations_done"] == whole["iterations_done"] - trains[1]
    assert row["iterations_done"] > sum(trains[:1])
    assert row["partial"] and row["truncated"] and row["finished"]
    assert row["status"].startswith("damaged MCAP (bytes ")
    # the record lost a chunk: the metrics come from the summary
    assert row["R_bar_ave"] == pytest.approx(whole["R_bar_ave"], rel=1e-9)
    status, lines = check_run(run)
    assert status == 1 and "metrics.mcap: damaged; recovered " in "\n".join(lines)


def test_a_data_section_crc_mismatch_is_damage(tmp_path):
    """A file written with the data-section CRC: a flipped byte inside a metadata value
    decodes, and only that CRC tells (as mcap's StreamReader told before)."""
    from mcap.writer import Writer

    f = tmp_path / "x.mcap"
    with open(f, "wb") as out:
        w = Writer(out, enable_data_crcs=True)
        w.start()
        w.add_metadata("config", {"yaml": "seed: 0\n"})
        sid = w.register_schema("s", "jsonschema", b"{}")
        cid = w.register_channel("/test", "json", sid)
        w.add_message(cid, 1, b'{"global_iteration": 1}', 1)
        w.finish()
    assert recover_mcap(f).complete
    data = f.read_bytes()
    f.write_bytes(data.replace(b"seed: 0", b"seed: 7"))
    m = recover_mcap(f)
    assert not m.complete and m.num_messages == 1 and "CRC" in m.error
