"""Running one cell of a study: a pure function of the cell, so any executor gives the same rows.

Each kind's rows are made by its runner (``suite.study.runners.RUNNERS``), imported by name, so a
cell's code fingerprint holds its own kind's runner only.
"""

from __future__ import annotations

import importlib
import time
from typing import Any

import pandas as pd

from suite.study.keys import cell_key
from suite.study.runners import RUNNERS


def runner_of(cell: dict[str, Any]) -> str:
    """The module that runs ``cell`` (its kind's runner)."""
    kind = cell.get("kind")
    if kind not in RUNNERS:
        raise ValueError(f"kind must be one of {', '.join(sorted(RUNNERS))}, got {kind!r}")
    return RUNNERS[str(kind)]


def run_cell(cell: dict[str, Any]) -> tuple[str, pd.DataFrame, float]:
    """(key, rows, wall seconds) of one cell; called in worker processes."""
    from suite.threads import limit_threads

    limit_threads()
    key = cell_key(cell)  # before any work: nothing a run does can change it
    runner = importlib.import_module(runner_of(cell))
    start = time.perf_counter()
    rows = runner.run(cell)
    rows.insert(0, "cell", key)
    rows.insert(0, "study", cell["study"])
    return key, rows, time.perf_counter() - start
