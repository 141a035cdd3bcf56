"""An ``optimality`` cell: as an ``evaluate`` cell, and for a method that ``proves`` (the
``exact`` method) each episode's proof in its rows."""

from __future__ import annotations

from typing import Any

import pandas as pd

from suite.env import EnvConfig
from suite.episodes import evaluate
from suite.methods import METHODS, make
from suite.study.runners import evaluate as evaluate_cell
from suite.study.runners.bounds import with_bounds


def run(cell: dict[str, Any]) -> pd.DataFrame:
    """The rows of an ``optimality`` cell."""
    cls = METHODS[cell["method"]]
    if not getattr(cls, "proves", False):
        return evaluate_cell.run(cell)
    config = EnvConfig.from_dict(cell["world"])
    method = make(cell["method"], config)
    extra = {"train_episodes": None, "train_timesteps": None, "train_seconds": 0.0}
    rows = evaluate(config, method, int(cell["episodes"]), int(cell["seed"]), extra=extra)
    proofs = [cls.proof_columns(p) for p in method.proofs]  # type: ignore[attr-defined]
    if len(proofs) != rows["episode"].nunique():
        raise RuntimeError(
            f"{cell['method']}: {len(proofs)} proofs for {rows['episode'].nunique()} episodes"
        )
    columns = pd.DataFrame(proofs)
    rows = rows.join(columns, on="episode")
    return with_bounds(rows, config)
