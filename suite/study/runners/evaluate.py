"""An ``evaluate`` cell: a method (trained first, if it learns) played on the cell's evaluation
episodes, each kept stage of its training too, decoded as the cell says, and moved to other team
sizes where the cell says so; every episode with its certified bound."""

from __future__ import annotations

import time
from typing import Any

import pandas as pd

from suite.env import EnvConfig
from suite.episodes import evaluate
from suite.meanfield import MeanFieldConfig
from suite.methods import METHODS, Budget, learner, make
from suite.methods.symmetry import decoded
from suite.study.runners.bounds import with_bounds


def run(cell: dict[str, Any]) -> pd.DataFrame:
    """The rows of an ``evaluate`` cell."""
    config = EnvConfig.from_dict(cell["world"])
    method, seed, train = cell["method"], int(cell["seed"]), cell.get("train")
    decodings = cell.get("decodings")  # None: the single decoding, rows without the column
    episodes = int(cell["episodes"])

    def played(acting: Any, extra: dict[str, Any], world: EnvConfig = config) -> pd.DataFrame:
        """The evaluation rows of ``acting``, once per decoding of the cell."""
        if decodings is None:
            return evaluate(world, acting, episodes, seed, extra=extra)
        frames = []
        for decoding in decodings:
            method_ = make(acting, world) if isinstance(acting, str) else acting
            found = evaluate(world, decoded(method_, decoding), episodes, seed, extra=extra)
            found["decoding"] = decoding
            frames.append(found)
        return pd.concat(frames, ignore_index=True)

    if not METHODS[method].learns:
        extra = {"train_episodes": None, "train_timesteps": None, "train_seconds": 0.0}
        return with_bounds(played(method, extra), config)
    assert train is not None
    cls = learner(method)
    hyper = dict(cell.get("hyperparameters") or {})
    budget = Budget.of({k: v for k, v in train.items() if k in ("episodes", "timesteps")})
    marks = sorted(int(c) for c in train.get("checkpoints", []) if int(c) < budget.value)
    start = time.perf_counter()
    policy = cls.train(
        config,
        budget,
        seed=seed,
        hyperparameters=hyper,
        meanfield=MeanFieldConfig.from_dict(cell.get("meanfield", {})),
        checkpoints=marks,
    )
    seconds = time.perf_counter() - start

    def trained(point: int) -> dict[str, Any]:  # the columns saying how the policy was trained
        return {
            "train_episodes": point if budget.unit == "episodes" else None,
            "train_timesteps": budget.to_robot_steps(config, point),
            "train_seconds": seconds,
            **cls.row_columns(hyper),
            **({"variant": cell["variant"]} if "variant" in cell else {}),
        }

    frames = []
    for mark in [*marks, None]:  # each kept stage, then the trained policy
        acting = policy if mark is None else policy.at_checkpoint(mark)
        extra = trained(budget.value if mark is None else mark)
        frames.append(played(acting, extra))
    rows = with_bounds(pd.concat(frames, ignore_index=True), config)
    moved = []
    for m in cell.get("transfer_to", []):  # the trained policy with other team sizes
        there = config.replace(n_robots=int(m))
        extra = {**trained(budget.value), "train_robots": config.n_robots}
        found = played(policy.moved_to(there), extra, there)
        moved.append(with_bounds(found, there))
    if moved:
        rows["train_robots"] = config.n_robots
        rows = pd.concat([rows, *moved], ignore_index=True)
    return rows
