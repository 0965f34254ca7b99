"""Reading a run's ``metrics.mcap`` back: records per topic, and the metadata."""

from __future__ import annotations

import json
from pathlib import Path

from mcap.reader import make_reader


def read_mcap(path: str | Path) -> tuple[dict[str, list[dict]], dict[str, dict]]:
    """All records by topic (in log order) and all metadata records by name."""
    topics: dict[str, list[dict]] = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        for _schema, channel, message in reader.iter_messages(log_time_order=False):
            topics.setdefault(channel.topic, []).append(json.loads(message.data))
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    return topics, meta
