"""The cell store of a study: finished cells, each verified before it is reused.

A study's results folder holds its cells twice over in form, once in substance:

- the **table** and **manifest** (``rows.csv.xz``, ``cells.json``), what is committed: every row
  once (``suite.study.table``), and per cell its key, its whole configuration, the rows' count and
  the SHA-256 of its block of the table, the fingerprint of the code its rows depend on
  (``suite.study.fingerprint.cell_fingerprint``), its wall time and the commit that made it;
- the **working area** ``cells/`` (ignored by git), where a run writes each cell as it finishes
  (``KEY.csv.gz``, then the marker ``KEY.json``), so that an interrupted run resumes; ``pack``
  moves them into the table and manifest when the run's cells are all done.

A cell is reused only if its record (marker or manifest entry) names this key, the settings it
recorded are today's (``suite.study.keys.holds``: a new setting with its default may be new, a
changed default is not), its rows have the recorded checksum and count, and today's code gives
it the same fingerprint; otherwise it is reported and run again (``reuse_stale`` keeps cells made
by other code, on purpose, and the study's meta says so). Only this module writes cell records.
"""

from __future__ import annotations

import gzip
import hashlib
import io
import json
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from suite.io import gzip_csv, json_text, write_bytes_atomic, write_text_atomic
from suite.study.fingerprint import cell_fingerprint
from suite.study.keys import cell_key, holds
from suite.study.table import (
    TABLE,
    TEXT_COLUMNS,
    block_checksum,
    compress,
    encode_table,
    parse_lines,
    read_lines,
)

#: a cell's rows file in the working area is KEY + this
ROWS_SUFFIX = ".csv.gz"
#: the study's manifest of its table's cells, beside the table
MANIFEST = "cells.json"
#: how ``check`` begins the reason for a cell made by other code
STALE = "made by other code"
#: how ``check`` begins the reason for a cell whose files are not what was written
DAMAGED = "damaged"
#: how ``check`` begins the reason for a cell whose record belongs to other settings
MISMATCHED = "mismatched"
#: the version of the manifest's layout
MANIFEST_SCHEMA = 1


def finding(why: str | None) -> str:
    """What ``check``'s reason says of a cell: ``ok``, ``missing``, ``damaged`` (its files are not
    what was written), ``mismatched`` (its record belongs to other settings) or ``stale`` (made by
    other code)."""
    if why is None:
        return "ok"
    for name, start in (("stale", STALE), ("damaged", DAMAGED), ("mismatched", MISMATCHED)):
        if why.startswith(start):
            return name
    return "missing"


@dataclass
class CellStore:
    """The ``cells/`` working area of one study at one scale, and the table and manifest beside
    it (in ``folder.parent``)."""

    folder: Path
    reuse_stale: bool = False
    #: key → why a stored cell was not reused (damaged, mismatched or made by other code)
    redone: dict[str, str] = field(default_factory=dict)
    #: keys of cells made by other code and kept because ``reuse_stale`` was given
    stale_reused: list[str] = field(default_factory=list)
    #: rows of the cells ``check`` verified, so that ``read`` does not parse them again
    _verified: dict[str, pd.DataFrame] = field(default_factory=dict, repr=False)
    _manifest: dict[str, dict[str, Any]] | None = field(default=None, repr=False)
    _table: tuple[list[str], pd.DataFrame, dict[str, tuple[int, int]]] | str | None = field(
        default=None, repr=False
    )
    #: a cell's rows parsed alone, where the table is not one row per line as its manifest says
    _blocks: dict[str, pd.DataFrame] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        self.folder = Path(self.folder)  # made by the first ``write``

    # ------------------------------------------------------------------ the committed record
    @property
    def home(self) -> Path:
        """The study's results folder: its table and manifest."""
        return self.folder.parent

    def manifest(self) -> dict[str, dict[str, Any]]:
        """Key → the manifest's entry of each cell in the table, in the table's order (empty
        when there is no manifest; a manifest that does not parse counts as none, and its
        cells as damaged)."""
        if self._manifest is None:
            path = self.home / MANIFEST
            self._manifest = {}
            if path.is_file():
                try:
                    entries = json.loads(path.read_text())["cells"]
                    self._manifest = {str(e["key"]): e for e in entries}
                except (OSError, ValueError, KeyError, TypeError):
                    self._manifest = {}
                    self._table = f"{DAMAGED}: {MANIFEST} is not a whole manifest"
        return self._manifest

    def _the_table(self) -> tuple[list[str], pd.DataFrame, dict[str, tuple[int, int]]] | str:
        """The table's lines, rows and each cell's (first, last) row, found by the cell column
        of its lines (each row starts with its study and cell), or why it cannot be read at
        all. A table that does not parse as a whole (a cut line) is read block by block, each
        block judged on its own."""
        if self._table is None:
            try:
                lines = read_lines(self.home / TABLE)
            except ValueError as err:
                self._table = f"{DAMAGED}: {TABLE} {str(err).split(': ', 1)[-1]}"
                return self._table
            spans: dict[str, tuple[int, int]] = {}
            broken: set[str] = set()
            current = None
            for i, line in enumerate(lines[1:]):
                parts = line.split(",", 2)
                key = parts[1] if len(parts) == 3 else ""
                if key != current and key in spans:
                    broken.add(key)  # its rows are not one block
                first = spans[key][0] if key == current else i
                spans[key] = (first, i + 1)
                current = key
            for key in broken:
                spans.pop(key, None)
            try:
                rows = parse_lines(lines)
                whole = len(rows) == len(lines) - 1
            except ValueError:
                whole = False
            if not whole:
                self._blocks = self._blockwise(lines, spans)
                rows = pd.DataFrame({"cell": [""] * (len(lines) - 1)})
            self._table = (lines, rows, spans)
        return self._table

    def _rows_of(self, key: str) -> pd.DataFrame:
        """A cell's rows in the table (``_the_table`` read it)."""
        if key in self._blocks:
            return self._blocks[key]
        table = self._the_table()
        assert not isinstance(table, str), table
        first, last = table[2][key]
        return table[1].iloc[first:last].reset_index(drop=True)

    def _blockwise(
        self, lines: list[str], spans: dict[str, tuple[int, int]]
    ) -> dict[str, pd.DataFrame]:
        """The rows of a table whose lines are not one row each as the manifest says: each
        block whose checksum holds, parsed alone (the others fail ``check``)."""
        entries = self.manifest()
        out = {}
        for key, (first, last) in spans.items():
            if key not in entries:
                continue
            block = lines[first + 1 : last + 1]
            if block_checksum(block) == entries[key].get("sha256"):
                try:
                    out[key] = parse_lines([lines[0], *block])
                except ValueError:
                    continue
        return out

    def _check_entry(self, key: str, cell: dict[str, Any], entry: dict[str, Any]) -> str | None:
        if str(entry.get("key")) != key or not isinstance(entry.get("cell"), dict):
            return f"{MISMATCHED}: its manifest entry belongs to another cell"
        if cell_key(entry["cell"]) != key or not holds(cell, entry["cell"]):
            return f"{MISMATCHED}: its manifest entry records other settings"
        table = self._the_table()
        if isinstance(table, str):
            return table
        lines, rows, spans = table
        if key not in spans:
            return f"{DAMAGED}: its rows in {TABLE} are missing or not one block"
        first, last = spans[key]
        if last - first != int(entry.get("rows", -1)):
            return f"{DAMAGED}: {TABLE} holds {last - first} of its rows, not {entry.get('rows')}"
        if block_checksum(lines[first + 1 : last + 1]) != entry.get("sha256"):
            return f"{DAMAGED}: its rows in {TABLE} do not have the recorded checksum"
        return self._accept(key, cell, self._rows_of(key), entry.get("code"))

    def _accept(self, key: str, cell: dict[str, Any], rows: pd.DataFrame, code: Any) -> str | None:
        """The last checks of a stored cell whose files are whole: its rows carry its key (then
        they are kept for ``read``), and today's code gives it the fingerprint ``code``."""
        if "cell" not in rows or not (rows["cell"] == key).all():
            return f"{MISMATCHED}: the rows are not this cell's"
        self._verified[key] = rows
        now = cell_fingerprint(cell)
        if code != now:
            return f"{STALE} ({code}, now {now})"
        return None

    # ------------------------------------------------------------------ the working area
    def _paths(self, key: str) -> tuple[Path, Path]:
        return self.folder / f"{key}{ROWS_SUFFIX}", self.folder / f"{key}.json"

    def write(
        self, key: str, cell: dict[str, Any], rows: pd.DataFrame, wall: float, commit: str = ""
    ) -> None:
        """Rows first, then the marker, in the working area: a cell counts as done only when
        both are whole, and rows whose marker could not be written are removed."""
        csv_path, marker = self._paths(key)
        self.folder.mkdir(parents=True, exist_ok=True)
        data = gzip_csv(rows)
        write_bytes_atomic(csv_path, data)
        record = {
            "key": key,
            "cell": cell,
            "rows": len(rows),
            "sha256": hashlib.sha256(data).hexdigest(),
            "code": cell_fingerprint(cell),
            "wall_seconds": wall,
            "commit": commit,
        }
        try:
            write_text_atomic(marker, json.dumps(record))
        except BaseException:  # no marker (a full disk, Ctrl-C): no orphan rows either
            if not marker.is_file():
                csv_path.unlink(missing_ok=True)
            raise

    def _check_marker(self, key: str, cell: dict[str, Any]) -> str | None:
        csv_path, marker = self._paths(key)
        try:
            record = json.loads(marker.read_text())
            recorded = (record["key"], record["cell"], record["rows"], record["sha256"])
        except (OSError, ValueError, KeyError, TypeError):
            return f"{DAMAGED}: the marker is not a whole cell record"
        if recorded[0] != key or not isinstance(recorded[1], dict):
            return f"{MISMATCHED}: the marker belongs to another cell"
        if cell_key(recorded[1]) != key or not holds(cell, recorded[1]):
            return f"{MISMATCHED}: the marker belongs to another cell"
        if not csv_path.is_file():
            return f"{DAMAGED}: the rows file is missing"
        data = csv_path.read_bytes()
        if hashlib.sha256(data).hexdigest() != recorded[3]:
            return f"{DAMAGED}: the rows file does not have the recorded checksum"
        try:
            rows = pd.read_csv(io.BytesIO(gzip.decompress(data)), dtype=TEXT_COLUMNS)
        except (OSError, EOFError, zlib.error, ValueError, pd.errors.ParserError):
            return f"{DAMAGED}: the rows file does not decompress or parse"
        if len(rows) != recorded[2]:
            return f"{MISMATCHED}: the rows are not this cell's"
        return self._accept(key, cell, rows, record.get("code"))

    # ------------------------------------------------------------------ both
    def check(self, key: str, cell: dict[str, Any]) -> str | None:
        """None if the stored cell can be reused; else why not ("missing" if never stored).
        A cell in the working area (a run's, not yet packed) is read there first."""
        if self._paths(key)[1].is_file():
            why = self._check_marker(key, cell)
            if why is None or key not in self.manifest():
                return why
        entry = self.manifest().get(key)
        if entry is None:
            return "missing"
        return self._check_entry(key, cell, entry)

    def recorded(self) -> dict[str, dict[str, Any]]:
        """Key → the configuration each stored cell recorded (manifest and working area), or
        None where its record does not parse."""
        out: dict[str, Any] = {k: e.get("cell") for k, e in self.manifest().items()}
        for marker in sorted(self.folder.glob("*.json")) if self.folder.is_dir() else []:
            key = marker.name.removesuffix(".json")
            try:
                out[key] = json.loads(marker.read_text())["cell"]
            except (OSError, ValueError, KeyError, TypeError):
                out.setdefault(key, None)
        return out

    def audit(self) -> dict[str, str | None]:
        """Every stored cell's key → None if it verifies against today's code (checksum, count,
        key and fingerprint), else why not; read from each record's own configuration, so it
        needs no spec."""
        out: dict[str, str | None] = {}
        damaged = self._table if isinstance(self._table, str) else None
        for key, cell in self.recorded().items():
            if not isinstance(cell, dict):
                out[key] = f"{DAMAGED}: the marker is not a whole cell record"
                continue
            out[key] = self.check(key, cell)
            self._verified.pop(key, None)
        if damaged and not out:  # a manifest that does not parse: its study is damaged
            out["(manifest)"] = damaged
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

    def entry(self, key: str) -> dict[str, Any]:
        """A stored cell's record (its working-area marker, else its manifest entry)."""
        marker = self._paths(key)[1]
        if marker.is_file():
            record = json.loads(marker.read_text())
            if record.get("key") == key:
                return dict(record)
        return dict(self.manifest()[key])

    def read(self, key: str) -> tuple[pd.DataFrame, float]:
        """(rows, wall seconds) of a stored cell (one ``check`` verified, or one written now)."""
        rows = self._verified.pop(key, None)
        if rows is None:
            csv_path, marker = self._paths(key)
            if marker.is_file():
                rows = pd.read_csv(csv_path, dtype=TEXT_COLUMNS, compression="gzip")
            else:
                rows = self._rows_of(key)
        return rows, float(self.entry(key)["wall_seconds"])

    # ------------------------------------------------------------------ packing
    def pack(
        self,
        keys: Sequence[str],
        frames: Sequence[pd.DataFrame],
        cells: Sequence[dict],
        records: dict[str, dict[str, Any]] | None = None,
    ) -> Packed:
        """The table and manifest of exactly these cells (in this order), to be written by
        ``Packed.write``; ``Packed.same`` says whether the files already hold them, line for
        line (then writing them changes nothing). Each cell's record (settings, fingerprint,
        wall time, commit) is its stored one, or ``records[key]`` where given."""
        entries = []
        for key, cell in zip(keys, cells):
            record = records[key] if records is not None else self.entry(key)
            entries.append(
                {
                    "key": key,
                    "cell": record.get("cell", cell),
                    "rows": int(record["rows"]),
                    "sha256": "",
                    "code": record.get("code"),
                    "wall_seconds": float(record["wall_seconds"]),
                    "commit": record.get("commit", ""),
                }
            )
        text, sums = encode_table(list(frames))
        for entry, digest in zip(entries, sums):
            entry["sha256"] = digest
        manifest = manifest_text(entries)
        path = self.home / MANIFEST
        same = path.is_file() and path.read_text() == manifest
        if same:  # the same records: the same table too, line for line?
            table = self._the_table()
            same = isinstance(table, tuple) and "\n".join(table[0]) + "\n" == text
        return Packed(self, list(keys), text, manifest, same)

    def clear(self, keys: Sequence[str]) -> None:
        """Remove these cells from the working area (once the table holds them)."""
        for key in keys:
            for path in self._paths(key):
                path.unlink(missing_ok=True)
        self._verified.clear()


@dataclass
class Packed:
    """A study's table and manifest as ``CellStore.pack`` made them."""

    store: CellStore
    keys: list[str]
    text: str
    manifest: str
    #: the files already hold them
    same: bool

    def write(self) -> None:
        """Write the table, then the manifest (a manifest always names a whole table); nothing
        when they are the same."""
        if not self.same:
            home = self.store.home
            write_bytes_atomic(home / TABLE, compress(self.text))
            write_text_atomic(home / MANIFEST, self.manifest)
        self.store._manifest, self.store._table, self.store._blocks = None, None, {}


def manifest_text(entries: list[dict[str, Any]]) -> str:
    """A manifest's text: its schema, then one line per cell (so a change shows as lines)."""
    body = ",\n".join("  " + json_text(e, indent=None) for e in entries)
    return f'{{"schema": {MANIFEST_SCHEMA}, "table": "{TABLE}", "cells": [\n{body}\n]}}\n'
