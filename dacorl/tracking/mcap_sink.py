"""The canonical record of a run: ``metrics.mcap``, JSON messages on JSON-schema channels."""

from __future__ import annotations

import json
from pathlib import Path

from mcap.writer import CompressionType, Writer

from dacorl.tracking.base import TOPICS, Sink


def _default(o):
    # numpy scalars and arrays end up in records; make them plain JSON
    if hasattr(o, "tolist"):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o)}")


def dumps(record: dict) -> bytes:
    return json.dumps(record, default=_default, allow_nan=True).encode()


class McapSink(Sink):
    def __init__(self, path: Path):
        self.path = Path(path)
        self._f = open(self.path, "wb")
        # data CRCs: a flipped byte anywhere (metadata text too) reads as damage, not as data
        self._w = Writer(self._f, compression=CompressionType.ZSTD, enable_data_crcs=True)
        self._w.start(profile="", library="dacorl")
        self._channels: dict[str, int] = {}
        self._seq: dict[str, int] = {}
        for topic, schema in TOPICS.items():
            body = {
                "$schema": "https://json-schema.org/draft/2020-12/schema",
                "type": "object",
                **schema,
            }
            sid = self._w.register_schema(
                name=topic.strip("/"), encoding="jsonschema", data=json.dumps(body).encode()
            )
            self._channels[topic] = self._w.register_channel(
                topic=topic, message_encoding="json", schema_id=sid
            )
            self._seq[topic] = 0

    def metadata(self, name, data):
        self._w.add_metadata(name, {k: str(v) for k, v in data.items()})

    def log(self, topic, record, time_ns):
        self._w.add_message(
            self._channels[topic],
            log_time=time_ns,
            publish_time=time_ns,
            data=dumps(record),
            sequence=self._seq[topic],
        )
        self._seq[topic] += 1

    def flush(self):
        # closes the chunk in progress so a killed run keeps everything up to here
        self._w.flush()

    def close(self):
        if self._f.closed:
            return
        try:
            self._w.finish()
        finally:  # the file is closed even when the footer cannot be written (a full disk)
            self._f.close()
