"""Atomic file writes: a reader never sees a half-written result, and a killed run leaves none.

Every file the suite writes (rows, markers, JSON, models) goes through ``atomic_path``: the writer
fills a temporary file in the same folder, renamed over the target only once it is complete.
"""

from __future__ import annotations

import gzip
import json
import math
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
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


def standard_json(data: Any) -> Any:
    """``data`` as standard JSON can hold it (RFC 8259 has no NaN or Infinity, which strict
    parsers such as JavaScript's ``JSON.parse`` and ``jq`` refuse): NaN becomes null, ±infinity the
    strings ``"inf"`` and ``"-inf"`` (``float("inf")`` reads them back), numpy scalars plain
    numbers; dicts, lists and tuples are converted throughout."""
    if isinstance(data, dict):
        return {k: standard_json(v) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [standard_json(v) for v in data]
    if isinstance(data, (bool, np.bool_)):
        return bool(data)
    if isinstance(data, np.integer):
        return int(data)
    if isinstance(data, (float, np.floating)):
        value = float(data)
        if math.isnan(value):
            return None
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return value
    return data


def json_text(data: Any, indent: int | None = 2, default: Any = repr) -> str:
    """``data`` as standard JSON text (``standard_json``; objects JSON cannot hold are written by
    ``default``)."""
    return json.dumps(standard_json(data), indent=indent, default=default, allow_nan=False)


def write_json_atomic(path: str | os.PathLike, data: Any, default: Any = repr) -> Path:
    """Write ``data`` as indented standard JSON atomically (``json_text``)."""
    return write_text_atomic(path, json_text(data, default=default))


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
