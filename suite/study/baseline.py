"""The CI reward baseline of the regression study: ``results/regression/baseline.json``.

Heuristics are recorded exactly (team objective of every seed × episode); learners as the mean
and the seed-to-seed standard deviation of their evaluated team objective after the CI-sized
training of the spec.
"""

from __future__ import annotations

import json
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from suite.io import write_text_atomic
from suite.methods import METHODS

BASELINE = Path(__file__).resolve().parents[2] / "results" / "regression" / "baseline.json"


def baseline_from_rows(rows: pd.DataFrame) -> dict[str, Any]:
    """The baseline record of a regression study's rows."""
    teams = rows.groupby(["method", "seed", "episode"])["objective"].first().reset_index()
    heuristics, learners = {}, {}
    for method, group in teams.groupby("method"):
        if METHODS[method].learns:
            per_seed = group.groupby("seed")["objective"].mean()
            learners[method] = {
                "objective_by_seed": [float(v) for v in per_seed],
                "mean": float(per_seed.mean()),
                "sd": float(per_seed.std(ddof=1)) if len(per_seed) > 1 else 0.0,
            }
        else:
            heuristics[method] = {
                f"{int(r.seed)}/{int(r.episode)}": float(r.objective) for r in group.itertuples()
            }
    world_columns = [
        "height",
        "width",
        "n_robots",
        "budget",
        "lengthscale",
        "variance",
        "nugget",
        "reward",
        "starts",
        "start_seed",
        "obs_mode",
    ]
    first = rows.iloc[0]
    return {
        "world": {
            c: (first[c].item() if isinstance(first[c], np.generic) else first[c])
            for c in world_columns
        },
        "heuristics": heuristics,
        "learners": learners,
        "written": datetime.now(timezone.utc).isoformat(timespec="seconds"),
    }


def diff(old: dict[str, Any] | None, new: dict[str, Any]) -> list[str]:
    """Readable differences between two baselines."""
    if old is None:
        return ["no previous baseline"]
    lines = []
    for method, values in new["heuristics"].items():
        before = old.get("heuristics", {}).get(method, {})
        moved = [k for k, v in values.items() if k not in before or abs(before[k] - v) > 1e-9]
        if moved:
            worst = max(abs(before.get(k, np.nan) - values[k]) for k in moved)
            lines.append(
                f"{method}: {len(moved)} of {len(values)} episodes moved (largest {worst:.3g} nats)"
            )
    for method, record in new["learners"].items():
        before = old.get("learners", {}).get(method)
        if before is None:
            lines.append(f"{method}: new, {record['mean']:.3f} ± {record['sd']:.3f}")
        elif abs(before["mean"] - record["mean"]) > 1e-9:
            lines.append(
                f"{method}: {before['mean']:.3f} → {record['mean']:.3f} (sd {record['sd']:.3f})"
            )
    return lines or ["no change"]


def update_baseline(rows: pd.DataFrame, path: Path = BASELINE) -> list[str]:
    """Write the baseline of ``rows`` to ``path``; returns the diff against the old one."""
    new = baseline_from_rows(rows)
    old = json.loads(path.read_text()) if path.is_file() else None
    write_text_atomic(path, json.dumps(new, indent=2))
    return diff(old, new)
