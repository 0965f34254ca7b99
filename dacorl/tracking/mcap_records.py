"""The MCAP format at the byte level, for :mod:`dacorl.tracking.reader`: one top-level record
at a position, and where intact records resume after damage.

Every top-level record is framed by its opcode and length, and every chunk carries a CRC of
its content: a record that does not decode (or a chunk whose CRC fails) is :class:`_Damage`,
and reading resumes at the first position from which well-formed records lead to a chunk whose
CRC checks or to the footer at the end of the file (:func:`_resume_at`).
"""

from __future__ import annotations

import io
import json
import re
import struct

import mcap.records
from mcap.data_stream import ReadDataStream
from mcap.exceptions import EndOfFile
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Footer, Message
from mcap.stream_reader import breakup_chunk

MAGIC = b"\x89MCAP0\r\n"
_HEAD = 9  # a record's opcode (1 byte) and length (8 bytes)
_FOOTER = _HEAD + 20  # the footer record: summary start, summary offset start, summary CRC
#: the reader of each record type, by opcode (Opcode.DATA_END -> mcap.records.DataEnd, ...)
_KINDS = {op: getattr(mcap.records, op.name.title().replace("_", "")) for op in Opcode}
_OPCODE = re.compile(rb"[\x01-\x0f]")  # where a record may start: the format's opcodes


class _Damage(Exception):
    """A record that is whole but does not decode, or a chunk whose CRC fails."""


def _why(e: Exception) -> str:
    if isinstance(e, _Damage):
        return str(e)
    return f"{type(e).__name__}: {e}" if str(e) else type(e).__name__


def _record_at(data: bytes, pos: int):
    """(end, record, items) of the top-level record at ``pos``; items: a chunk's channels and
    messages (decoded JSON) in order. Raises EndOfFile when the record runs past the end of
    the data, _Damage when it is whole but does not decode."""
    if pos + _HEAD > len(data):
        raise EndOfFile()
    op, (length,) = data[pos], struct.unpack_from("<Q", data, pos + 1)
    end = pos + _HEAD + length
    if end > len(data):
        raise EndOfFile()
    if op not in _KINDS:
        raise _Damage(f"unknown opcode 0x{op:02x} at byte {pos}")
    stream = ReadDataStream(io.BytesIO(data[pos + _HEAD : end]))
    try:
        rec = Message.read(stream, length) if op == Opcode.MESSAGE else _KINDS[op].read(stream)
        inner = breakup_chunk(rec, validate_crc=True) if isinstance(rec, Chunk) else [rec]
        items = [
            (r.channel_id, json.loads(r.data)) if isinstance(r, Message) else r
            for r in inner
            if isinstance(r, Message | Channel)
        ]
    except Exception as e:  # noqa: BLE001 - whatever fails to decode is damage
        raise _Damage(_why(e)) from None
    if isinstance(rec, Footer) and not MAGIC.startswith(data[end : end + len(MAGIC)]):
        raise _Damage("no magic after the footer")  # (a cut inside the magic loses nothing)
    return end, rec, items


def _anchored(data: bytes, pos: int) -> bool:
    """Whether well-formed records from ``pos`` lead to a chunk whose CRC checks or to the
    footer at the end of the file: a place where reading may resume after damage."""
    while True:
        try:
            end, rec, _ = _record_at(data, pos)
        except (EndOfFile, _Damage):
            return False
        if isinstance(rec, Chunk):
            return rec.uncompressed_crc != 0
        if isinstance(rec, Footer):
            return len(data) <= end + len(MAGIC)
        pos = end


def _resume_at(data: bytes, pos: int, declared_end: int | None, after: int) -> int | None:
    """Where intact records resume after the damaged record at ``pos``: the end its length
    declares if an anchored record starts there, else the first anchored position after
    ``after``; None when nothing intact follows (a cut tail). ``after`` is the start of the
    last record read: a damaged length there sends reading into the middle of the next
    record, and that record is found again from there."""
    if declared_end is not None and declared_end <= len(data) and _anchored(data, declared_end):
        return declared_end
    for m in _OPCODE.finditer(data, after + 1):
        p = m.start()
        if p + _HEAD > len(data):
            return None
        if p + _HEAD + struct.unpack_from("<Q", data, p + 1)[0] <= len(data) and _anchored(data, p):
            return p
    return None


def _summary_channels(data: bytes) -> dict[int, str]:
    """Channel id -> topic from the summary section, when the footer and it are intact."""
    foot = len(data) - len(MAGIC) - _FOOTER
    if foot < len(MAGIC) or data[-len(MAGIC) :] != MAGIC or data[foot] != Opcode.FOOTER:
        return {}
    pos, out = struct.unpack_from("<Q", data, foot + _HEAD)[0], {}
    while 0 < pos < foot:
        try:
            pos, rec, _ = _record_at(data, pos)
        except (EndOfFile, _Damage):
            break
        if isinstance(rec, Channel):
            out[rec.id] = rec.topic
    return out
