"""A study's stored cells: the time each took (the cell store's ``wall_seconds``) beside the dry
run's estimate of it at today's bench figures, by method, input and team size.

    python tools/estimate_vs_real.py STUDY [--results remake/results] [--by n_robots]

Only cells whose marker and rows are both stored are read (the store writes the marker last), so
it runs while the study does. The estimate is
``suite.study.dryrun.cell_cost``'s, without the certified bounds (the cells of one world, seed
and episode share them) and without a study's start-up and report; the real time is the cell's
own, bounds included. Ratios above 1 are cells the dry run underestimates.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import pandas as pd

from suite.study.dryrun import cell_cost, load_rates


def table(study: str, results: Path, by: str = "n_robots") -> pd.DataFrame:
    """One row per method, input and value of ``by``: cells, their real and estimated seconds
    (mean per cell) and real ÷ estimated."""
    folder = results / study / "cells"
    if not folder.is_dir():
        raise SystemExit(f"no cell store at {folder}: run python -m suite.study {study} first")
    rates = load_rates(results)
    rows = []
    for path in sorted(folder.glob("*.json")):
        stored = json.loads(path.read_text())
        if not (folder / f"{path.stem}.csv.gz").is_file():
            continue  # a damaged cell: the store writes its rows before its marker
        cell = stored["cell"]
        world = cell["world"]
        if by not in world and by not in cell:
            raise SystemExit(f"{by!r} is not a field of {study}'s cells or their worlds")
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
        raise SystemExit(f"no finished cell in {folder}")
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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("study")
    parser.add_argument("--results", type=Path, default=Path("results"))
    parser.add_argument("--by", default="n_robots", help="a field of the cells' world or cell")
    args = parser.parse_args(argv)
    frame = table(args.study, args.results, args.by)
    print(frame.to_string(index=False, float_format=lambda x: f"{x:,.2f}"))
    real, estimate = frame["real_s"] * frame["cells"], frame["estimate_s"] * frame["cells"]
    print(
        f"\n{int(frame['cells'].sum())} cells: {real.sum() / 3600:.2f} h of cell time, "
        f"estimated {estimate.sum() / 3600:.2f} h ({real.sum() / estimate.sum():.2f}×)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
