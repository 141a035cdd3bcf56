"""Verify the record by rerunning: cells drawn at random (or named) are run again with today's
code and their rows compared with the stored ones.

Rows are compared column by column: exactly, but floating-point columns to the policy's
``float_tolerance`` (relative or absolute: the same code on another CPU can differ in the last
bits of a BLAS reduction) and but the columns that measure time (``timing_columns``). A column the
stored table holds only because other cells have it (empty in this cell's rows) is not a
difference. Any difference is reported naming the study, the cell, the column and the first row
where it differs.
"""

from __future__ import annotations

import io
import random
import time
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from suite.study.policy import policy
from suite.study.spec import record_studies
from suite.study.store import CellStore, finding
from suite.study.table import TEXT_COLUMNS


def compare(stored: pd.DataFrame, fresh: pd.DataFrame) -> list[str]:
    """Where a cell's stored rows and its rerun's differ: ``column: row i: stored != rerun``
    (empty when they are the same but for timing columns)."""
    rules = policy()
    extra = [c for c in stored.columns if c not in fresh.columns]
    if any(stored[c].notna().any() for c in extra):
        return [f"columns: stored has {extra}, the rerun does not"]
    stored = stored.drop(columns=extra)
    if list(stored.columns) != list(fresh.columns):
        return [f"columns: stored {list(stored.columns)}, the rerun {list(fresh.columns)}"]
    if len(stored) != len(fresh):
        return [f"rows: stored {len(stored)}, the rerun {len(fresh)}"]
    out = []
    for column in stored.columns:
        if column in rules.timing_columns:
            continue
        a, b = stored[column].reset_index(drop=True), fresh[column].reset_index(drop=True)
        same = (a == b) | (a.isna() & b.isna())
        if pd.api.types.is_numeric_dtype(a) and pd.api.types.is_numeric_dtype(b):
            tol = rules.float_tolerance
            near = np.isclose(a.astype(float), b.astype(float), rtol=tol, atol=tol)
            same = same | pd.Series(near, index=a.index)
        if not bool(same.all()):
            i = int((~same).to_numpy().argmax())
            x, y = a.iloc[i], b.iloc[i]
            x, y = (v.item() if hasattr(v, "item") else v for v in (x, y))
            out.append(f"{column}: row {i}: stored {x!r} != rerun {y!r}")
    return out


@dataclass
class Drawn:
    """A stored cell drawn for a rerun."""

    study: str
    key: str
    cell: dict[str, Any]
    wall_seconds: float


def stored_cells(results: Path, studies: Iterable[str]) -> list[Drawn]:
    """Every cell of the studies' manifests."""
    out = []
    for name in studies:
        store = CellStore(results / name / "cells")
        for key, entry in store.manifest().items():
            out.append(Drawn(name, key, entry["cell"], float(entry["wall_seconds"])))
    return out


def draw(
    results: Path,
    sample: int,
    studies: list[str] | None = None,
    cells: list[str] | None = None,
    max_cell_seconds: float | None = None,
    seed: int = 0,
) -> list[Drawn]:
    """The cells to rerun: those named (``cells``, keys), else ``sample`` drawn at random with
    ``seed`` among the studies' cells whose recorded wall time is at most ``max_cell_seconds``
    (None: any). ValueError naming what is not there."""
    names = studies or record_studies()
    unknown = [n for n in names if n not in record_studies()]
    if unknown:
        raise ValueError(f"study must be one of {record_studies()}, got {unknown}")
    pool = stored_cells(results, names)
    if cells:
        by_key = {d.key: d for d in pool}
        missing = [k for k in cells if k not in by_key]
        if missing:
            raise ValueError(f"no stored cell {missing} in {', '.join(names)}")
        return [by_key[k] for k in cells]
    if max_cell_seconds is not None:
        pool = [d for d in pool if d.wall_seconds <= max_cell_seconds]
    if not pool:
        raise ValueError(f"no stored cell to draw from in {', '.join(names)}")
    return random.Random(seed).sample(pool, min(sample, len(pool)))


def rerun(results: Path, drawn: Drawn) -> tuple[list[str], float]:
    """(the differences, seconds) of one drawn cell rerun with today's code."""
    from suite.study.cells import run_cell

    store = CellStore(results / drawn.study / "cells")
    why = store.check(drawn.key, drawn.cell)
    if finding(why) not in ("ok", "stale"):  # a stale cell is what a rerun tells about
        return [f"stored: {why}"], 0.0
    stored = store.read(drawn.key)[0]
    start = time.perf_counter()
    _, rows, _ = run_cell(drawn.cell)
    seconds = time.perf_counter() - start
    fresh = pd.read_csv(io.StringIO(rows.to_csv(index=False)), dtype=TEXT_COLUMNS)
    return compare(stored, fresh), seconds
