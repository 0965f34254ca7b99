"""The one way this platform replaces a file: write a sibling temporary file, then rename it
over the target. A reader (or a kill at any instant) sees the old file or the new one, never
a part of one."""

from __future__ import annotations

import os
from pathlib import Path


def write_atomic(path: str | os.PathLike, data: bytes | str) -> Path:
    """Replace ``path`` by ``data`` atomically (text is UTF-8); returns the path."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.write_bytes(data.encode() if isinstance(data, str) else data)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)  # a full disk leaves no partial temporary behind
        raise
    return path
