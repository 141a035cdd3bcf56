"""Atomic file writes: a reader never sees a half-written result, and a killed run leaves none.

Every file the suite writes (rows, markers, JSON, models) goes through ``atomic_path``: the writer
fills a temporary file in the same folder, renamed over the target only once it is complete.
"""

from __future__ import annotations

import gzip
import json
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pandas as pd


def _umask_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


@contextmanager
def atomic_path(path: str | os.PathLike, suffix: str = ".tmp") -> Iterator[Path]:
    """A temporary path beside ``path`` for the caller to write; renamed onto ``path`` when the
    block exits normally, removed when it raises. ``suffix`` keeps writers that look at the file
    name (SB3's ``save`` appends ``.zip`` otherwise) writing where they are told."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        os.chmod(tmp, _umask_mode())  # mkstemp makes 0600 files; results are for everyone
        os.replace(tmp, path)
    except BaseException:
        if tmp.exists():
            tmp.unlink()
        raise


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="", encoding="utf-8") as handle:
            handle.write(text)
    return Path(path)


def write_json_atomic(path: str | os.PathLike, data: Any) -> Path:
    """Write ``data`` as indented JSON atomically (objects JSON cannot hold are written as repr)."""
    return write_text_atomic(path, json.dumps(data, indent=2, default=repr))


def write_bytes_atomic(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def gzip_csv(frame: pd.DataFrame) -> bytes:
    """A DataFrame as gzip-compressed CSV, the same bytes for the same rows (no time stamp)."""
    return gzip.compress(frame.to_csv(index=False).encode("utf-8"), mtime=0)


def write_csv_atomic(frame: pd.DataFrame, path: str | os.PathLike) -> Path:
    """Write a DataFrame as CSV, atomically; gzip-compressed when ``path`` ends in ``.gz``."""
    if str(path).endswith(".gz"):
        return write_bytes_atomic(path, gzip_csv(frame))
    return write_text_atomic(path, frame.to_csv(index=False))
