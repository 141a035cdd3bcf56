"""A study's committed table: every row of its cells, stored once, compactly.

``rows.csv.xz`` is the study's rows as one CSV (xz-compressed), cell after cell in the order of
its manifest (``suite.study.store.MANIFEST``), each cell's rows a block of lines whose SHA-256
the manifest records. The one column that is encoded is ``path``, a robot's cells as JSON text
(``[[r, c], …]``, as ``suite.episodes`` writes it): it is stored as its start cell and one digit
per move, the move's index in ``MOVES`` (N, NE, E, SE, S, SW, W, NW), ``r3c4:0127``. A path that
is not a chain of moves is stored as it is. ``load_rows`` gives the rows with ``path`` as JSON
text again, byte for byte what the cells made.
"""

from __future__ import annotations

import hashlib
import io
import json
import lzma
import re
from collections.abc import Iterable, Sequence
from pathlib import Path

import pandas as pd

from suite.env.config import MOVES

#: a study's table, in its results folder
TABLE = "rows.csv.xz"
#: columns read as text: a key such as "4e88510255179688" must not become a float
TEXT_COLUMNS = {"cell": str, "study": str}
#: xz's preset: 6 (its default) is within 2% of 9 on these tables, at a third of the time
PRESET = 6
_DIGIT = {move: str(i) for i, move in enumerate(MOVES)}
_COMPACT = re.compile(r"r(\d+)c(\d+):([0-7]*)")


def encode_path(text: str) -> str:
    """The compact form of a path's JSON text (the text itself where it is not a move chain)."""
    if not isinstance(text, str) or not text.startswith("[["):
        return text
    cells = json.loads(text)
    moves = []
    for (r0, c0), (r1, c1) in zip(cells, cells[1:]):
        digit = _DIGIT.get((r1 - r0, c1 - c0))
        if digit is None:
            return text
        moves.append(digit)
    encoded = f"r{cells[0][0]}c{cells[0][1]}:" + "".join(moves)
    return encoded if decode_path(encoded) == text else text


def decode_path(code: str) -> str:
    """A path's JSON text from its compact form (any other text as it is)."""
    found = _COMPACT.fullmatch(code) if isinstance(code, str) else None
    if found is None:
        return code
    r, c = int(found.group(1)), int(found.group(2))
    parts = [f"[{r}, {c}]"]
    for digit in found.group(3):
        dr, dc = MOVES[int(digit)]
        r, c = r + dr, c + dc
        parts.append(f"[{r}, {c}]")
    return "[" + ", ".join(parts) + "]"


def block_checksum(lines: Iterable[str]) -> str:
    """The SHA-256 of a cell's block of lines (each without its line break)."""
    digest = hashlib.sha256()
    for line in lines:
        digest.update(line.encode() + b"\n")
    return digest.hexdigest()


def encode_table(frames: Sequence[pd.DataFrame]) -> tuple[str, list[str]]:
    """(the table's text, each frame's block checksum) of the frames, in order: their rows with
    the union of their columns (as ``pd.concat`` orders them), ``path`` encoded; ``compress``
    makes the file of it."""
    rows = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    if "path" in rows:
        rows["path"] = [encode_path(p) for p in rows["path"]]
    text = rows.to_csv(index=False, lineterminator="\n")
    lines = text.split("\n")[:-1]  # the text ends with a line break
    if len(lines) != len(rows) + 1:
        raise ValueError("a row holds a line break: the table stores one row per line")
    sums, at = [], 1
    for frame in frames:
        sums.append(block_checksum(lines[at : at + len(frame)]))
        at += len(frame)
    return text, sums


def compress(text: str) -> bytes:
    """The table file of a table's text."""
    return lzma.compress(text.encode(), preset=PRESET)


def read_lines(path: Path) -> list[str]:
    """A table's lines (each without its line break); ``ValueError`` if it does not
    decompress."""
    try:
        text = lzma.decompress(path.read_bytes()).decode()
    except (OSError, lzma.LZMAError, UnicodeDecodeError, EOFError) as err:
        raise ValueError(f"{path} does not decompress: {err}") from err
    return text.split("\n")[:-1] if text.endswith("\n") else text.split("\n")


def parse_lines(lines: list[str]) -> pd.DataFrame:
    """The rows of a table's lines (its header first), ``path`` decoded; ``ValueError`` if
    they do not parse."""
    try:
        rows = pd.read_csv(io.StringIO("\n".join(lines) + "\n"), dtype=TEXT_COLUMNS)
    except (ValueError, pd.errors.ParserError, pd.errors.EmptyDataError) as err:
        raise ValueError(f"the table does not parse: {err}") from err
    if "path" in rows:
        rows["path"] = [decode_path(p) for p in rows["path"]]
    return rows


def read_table(path: Path) -> tuple[list[str], pd.DataFrame]:
    """(the table's lines, its rows with ``path`` decoded) of a committed table; raises
    ``ValueError`` if it does not decompress or parse."""
    lines = read_lines(path)
    try:
        return lines, parse_lines(lines)
    except ValueError as err:
        raise ValueError(f"{path} does not parse: {err}") from err


def load_rows(folder: str | Path) -> pd.DataFrame:
    """A study's rows (``folder/rows.csv.xz``), ``path`` as JSON text: what its figures, claims
    and report read."""
    return read_table(Path(folder) / TABLE)[1]
