"""A study's stored cells: the time each took (the cell store's ``wall_seconds``) beside the dry
run's estimate of it at today's bench figures, by method, input and team size.

    python -m suite.record estimates STUDY [--results remake/results] [--by n_robots]

The cells of its manifest are read, and those of its working area whose marker and rows are both
stored (the store writes the marker last), so it runs while the study does. The estimate is
``suite.study.dryrun.cell_cost``'s, without the certified bounds (the cells of one world, seed
and episode share them) and without a study's start-up and report; the real time is the cell's
own, bounds included. Ratios above 1 are cells the dry run underestimates.
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from suite.study.dryrun import cell_cost, load_rates


def table(study: str, results: Path, by: str = "n_robots") -> pd.DataFrame:
    """One row per method, input and value of ``by``: cells, their real and estimated seconds
    (mean per cell) and real ÷ estimated."""
    from suite.study.store import CellStore

    folder = results / study / "cells"
    store = CellStore(folder)
    found = list(store.manifest().values())
    if not folder.is_dir() and not found:
        raise ValueError(
            f"no cell store at {results / study}: run python -m suite.study {study} first"
        )
    rates = load_rates(results)
    for path in sorted(folder.glob("*.json")) if folder.is_dir() else []:
        if (folder / f"{path.stem}.csv.gz").is_file():  # else being written: rows come first
            found.append(json.loads(path.read_text()))
    rows = []
    for stored in found:
        cell = stored["cell"]
        world = cell["world"]
        if by not in world and by not in cell:
            raise ValueError(f"{by!r} is not a field of {study}'s cells or their worlds")
        estimate = cell_cost(cell, rates).seconds
        rows.append(
            {
                "method": cell["method"],
                "input": world.get("obs_mode", ""),
                by: world.get(by, cell.get(by)),
                "real_s": float(stored["wall_seconds"]),
                "estimate_s": estimate,
            }
        )
    if not rows:
        raise ValueError(f"no finished cell in {results / study}")
    frame = pd.DataFrame(rows)
    out = (
        frame.groupby(["method", "input", by], dropna=False)
        .agg(
            cells=("real_s", "size"),
            real_s=("real_s", "mean"),
            estimate_s=("estimate_s", "mean"),
        )
        .reset_index()
    )
    out["real_over_estimate"] = out["real_s"] / out["estimate_s"]
    return out


def report(study: str, results: Path, by: str = "n_robots") -> str:
    """The table and its total, as ``python -m suite.record estimates`` prints them."""
    frame = table(study, results, by)
    real, estimate = frame["real_s"] * frame["cells"], frame["estimate_s"] * frame["cells"]
    return (
        frame.to_string(index=False, float_format=lambda x: f"{x:,.2f}")
        + f"\n\n{int(frame['cells'].sum())} cells: {real.sum() / 3600:.2f} h of cell time, "
        f"estimated {estimate.sum() / 3600:.2f} h ({real.sum() / estimate.sum():.2f}×)"
    )
