"""The cell store of a study: finished cells, each verified before it is reused.

A cell is stored as ``KEY.csv.gz`` (its rows, gzip-compressed CSV) and ``KEY.json`` (the marker,
written after the rows): the cell's configuration, its key, the rows' count and the SHA-256 of the
compressed file, the wall time and the fingerprint of the code its rows depend on
(``suite.study.fingerprint.cell_fingerprint``: the modules the cell's computation imports,
docstrings, comments and formatting apart). A cell is reused only if its marker parses, names this
key and this configuration, its rows file has the recorded checksum and count and every row
carries the key, and today's code gives it the same fingerprint; otherwise it is reported and run
again (``reuse_stale`` keeps cells made by other code, on purpose, and the study's meta says so).
Editing a figure, a claim check, a report or the docs leaves every stored cell valid; editing a
method reruns that method's cells.
"""

from __future__ import annotations

import gzip
import hashlib
import io
import json
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from suite.io import gzip_csv, write_bytes_atomic, write_text_atomic
from suite.study.fingerprint import cell_fingerprint
from suite.study.keys import cell_key

#: columns read as text: a key such as "4e88510255179688" must not become a float
TEXT_COLUMNS = {"cell": str, "study": str}
#: a cell's rows file is KEY + this
ROWS_SUFFIX = ".csv.gz"
#: how ``check`` begins the reason for a cell made by other code
STALE = "made by other code"


@dataclass
class CellStore:
    """The ``cells/`` folder of one study at one scale."""

    folder: Path
    reuse_stale: bool = False
    #: make the folder (False: only read what is there, as ``--dry-run`` does)
    create: bool = True
    #: key → why a stored cell was not reused (damaged, mismatched or made by other code)
    redone: dict[str, str] = field(default_factory=dict)
    #: keys of cells made by other code and kept because ``reuse_stale`` was given
    stale_reused: list[str] = field(default_factory=list)
    #: rows of the cells ``check`` verified, so that ``read`` does not parse them again
    _verified: dict[str, pd.DataFrame] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        if self.create:
            self.folder.mkdir(parents=True, exist_ok=True)

    def _paths(self, key: str) -> tuple[Path, Path]:
        return self.folder / f"{key}{ROWS_SUFFIX}", self.folder / f"{key}.json"

    def write(self, key: str, cell: dict[str, Any], rows: pd.DataFrame, wall: float) -> None:
        """Rows first, then the marker: a cell counts as done only when both are whole, and rows
        whose marker could not be written are removed."""
        csv_path, marker = self._paths(key)
        data = gzip_csv(rows)
        write_bytes_atomic(csv_path, data)
        record = {
            "key": key,
            "cell": cell,
            "rows": len(rows),
            "sha256": hashlib.sha256(data).hexdigest(),
            "code": cell_fingerprint(cell),
            "wall_seconds": wall,
        }
        try:
            write_text_atomic(marker, json.dumps(record))
        except BaseException:  # no marker (a full disk, Ctrl-C): no orphan rows either
            if not marker.is_file():
                csv_path.unlink(missing_ok=True)
            raise

    def check(self, key: str, cell: dict[str, Any]) -> str | None:
        """None if the stored cell can be reused; else why not ("missing" if never stored)."""
        csv_path, marker = self._paths(key)
        if not marker.is_file():
            return "missing"
        try:
            record = json.loads(marker.read_text())
            recorded = (record["key"], record["cell"], record["rows"], record["sha256"])
        except (OSError, ValueError, KeyError, TypeError):
            return "damaged: the marker is not a whole cell record"
        if recorded[0] != key or cell_key(recorded[1]) != key or recorded[1] != cell:
            return "mismatched: the marker belongs to another cell"
        if not csv_path.is_file():
            return "damaged: the rows file is missing"
        data = csv_path.read_bytes()
        if hashlib.sha256(data).hexdigest() != recorded[3]:
            return "damaged: the rows file does not have the recorded checksum"
        try:
            rows = pd.read_csv(io.BytesIO(gzip.decompress(data)), dtype=TEXT_COLUMNS)
        except (OSError, EOFError, zlib.error, ValueError, pd.errors.ParserError):
            return "damaged: the rows file does not decompress or parse"
        if len(rows) != recorded[2] or "cell" not in rows or not (rows["cell"] == key).all():
            return "mismatched: the rows are not this cell's"
        self._verified[key] = rows
        now = cell_fingerprint(cell)
        if record.get("code") != now:
            return f"{STALE} ({record.get('code')}, now {now})"
        return None

    def audit(self) -> dict[str, str | None]:
        """Every stored cell's key → None if it verifies against today's code (checksum, count,
        key and fingerprint), else why not; read from each marker's own configuration, so it
        needs no spec."""
        out: dict[str, str | None] = {}
        for marker in sorted(self.folder.glob("*.json")) if self.folder.is_dir() else []:
            key = marker.name.removesuffix(".json")
            try:
                cell = json.loads(marker.read_text())["cell"]
            except (OSError, ValueError, KeyError, TypeError):
                out[key] = "damaged: the marker is not a whole cell record"
                continue
            out[key] = self.check(key, cell)
            self._verified.pop(key, None)
        return out

    def usable(self, why: str | None) -> bool:
        """Whether a cell ``check`` said ``why`` of is reused: verified, or stale on purpose."""
        return why is None or (self.reuse_stale and why.startswith(STALE))

    def finished(self, cells: list[dict[str, Any]], keys: list[str]) -> int:
        """How many of the cells are stored and reusable."""
        return sum(self.usable(self.check(k, c)) for c, k in zip(cells, keys))

    def todo(self, cells: list[dict[str, Any]], keys: list[str]) -> list[dict[str, Any]]:
        """The cells to run: missing ones, and stored ones that fail ``check`` (recorded in
        ``redone``)."""
        out = []
        for cell, key in zip(cells, keys):
            why = self.check(key, cell)
            if self.usable(why):
                if why is not None:
                    self.stale_reused.append(key)
                continue
            if why is not None and why != "missing":
                self.redone[key] = why
            out.append(cell)
        return out

    def read(self, key: str) -> tuple[pd.DataFrame, float]:
        """(rows, wall seconds) of a stored cell."""
        csv_path, marker = self._paths(key)
        rows = self._verified.pop(key, None)
        if rows is None:  # written in this run
            rows = pd.read_csv(csv_path, dtype=TEXT_COLUMNS, compression="gzip")
        return rows, float(json.loads(marker.read_text())["wall_seconds"])
