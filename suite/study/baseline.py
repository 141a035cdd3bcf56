"""The CI reward baseline of the regression study: ``suite/data/regression/baseline.json``, shipped
with the package (``--update-baseline`` rewrites it, in a source checkout only).

Heuristics are recorded exactly (team objective of every seed × episode); each learner × input as
the per-seed objectives of ``BASELINE_SEEDS`` seeds after the CI-sized training of the spec, with
the floor CI holds a new ``CI_SEEDS``-seed mean to.

The floor is a one-sided prediction bound. If a change to the code only reshuffles a learner's
randomness, a new k-seed mean and the baseline's m-seed mean are draws of the same seed
distribution (assumed normal), so (new − baseline) / (s·√(1/k + 1/m)) is Student-t with m − 1
degrees of freedom, s the baseline's seed-to-seed standard deviation. With L learner rows and a
false-alarm rate of at most ``FALSE_ALARM_RATE`` per CI run across all of them (Bonferroni: α =
rate / L each), the floor is mean − t_{1−α, m−1} · s · √(1/k + 1/m). ``tests/test_regression.py``
checks the rate by simulation.
"""

from __future__ import annotations

import json
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats as sps

from suite.io import write_json_atomic
from suite.methods import METHODS
from suite.schema import WORLD_FIELDS

BASELINE = Path(__file__).resolve().parents[1] / "data" / "regression" / "baseline.json"
#: seeds the baseline is recorded from (``--update-baseline`` runs them) and seeds CI runs
BASELINE_SEEDS, CI_SEEDS = 10, 3
#: the chance, per CI run, that some learner falls below its floor by randomness alone
FALSE_ALARM_RATE = 0.01


def floor(
    mean: float, sd: float, m: int, k: int, learners: int, rate: float = FALSE_ALARM_RATE
) -> float:
    """The one-sided prediction bound for a new k-seed mean given an m-seed baseline (see above)."""
    if m < 2:
        raise ValueError(f"a floor needs a baseline of at least 2 seeds, got {m}")
    alpha = rate / learners
    return float(mean - sps.t.ppf(1 - alpha, m - 1) * sd * np.sqrt(1 / k + 1 / m))


def learner_key(method: str, obs_mode: str) -> str:
    """A learner row of the baseline: ``method/obs_mode``."""
    return f"{method}/{obs_mode}"


def baseline_from_rows(rows: pd.DataFrame) -> dict[str, Any]:
    """The baseline record of a regression study's rows."""
    teams = (
        rows.groupby(["method", "obs_mode", "seed", "episode"])["objective"].first().reset_index()
    )
    heuristics: dict[str, dict[str, float]] = {}
    learners: dict[str, dict[str, Any]] = {}
    for (method, mode), group in teams.groupby(["method", "obs_mode"]):
        if METHODS[method].learns:
            per_seed = group.groupby("seed")["objective"].mean()
            learners[learner_key(method, mode)] = {
                "objective_by_seed": [float(v) for v in per_seed],
                "seeds": len(per_seed),
                "mean": float(per_seed.mean()),
                "sd": float(per_seed.std(ddof=1)) if len(per_seed) > 1 else 0.0,
            }
        else:
            heuristics[method] = {
                f"{int(r.seed)}/{int(r.episode)}": float(r.objective) for r in group.itertuples()
            }
    for record in learners.values():
        if record["seeds"] >= 2:
            record["floor"] = floor(
                record["mean"], record["sd"], record["seeds"], CI_SEEDS, len(learners)
            )
    first = rows.iloc[0]
    return {
        "world": {
            c: (first[c].item() if isinstance(first[c], np.generic) else first[c])
            for c in WORLD_FIELDS
        },
        "floor": {
            "false_alarm_rate_per_ci_run": FALSE_ALARM_RATE,
            "ci_seeds": CI_SEEDS,
            "learner_rows": len(learners),
            "rule": "mean − t_{1−α, m−1} · sd · √(1/k + 1/m), α = rate / learner_rows",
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
        moved = [k for k, v in values.items() if k in before and abs(before[k] - v) > 1e-9]
        added = [k for k in values if k not in before]
        if moved:
            worst = max(abs(before[k] - values[k]) for k in moved)
            lines.append(
                f"{method}: {len(moved)} of {len(values)} episodes moved (largest {worst:.3g} nats)"
            )
        if added:
            lines.append(f"{method}: {len(added)} episodes new")
    for kind in ("heuristics", "learners"):
        for method in sorted(set(old.get(kind, {})) - set(new[kind])):
            lines.append(f"{method}: dropped")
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
    write_json_atomic(path, new)
    return diff(old, new)
