"""A ``scaling`` cell: a learner's wall seconds per training episode once training runs."""

from __future__ import annotations

from typing import Any

import pandas as pd

from suite.env import EnvConfig
from suite.methods import learner
from suite.schema import config_columns


def run(cell: dict[str, Any]) -> pd.DataFrame:
    """The row of a ``scaling`` cell."""
    config = EnvConfig.from_dict(cell["world"])
    timed = int(cell["timed_episodes"])
    seconds = learner(cell["method"]).seconds_per_episode(
        config,
        int(cell["warmup_episodes"]),
        timed,
        seed=int(cell["seed"]),
        hyperparameters=dict(cell.get("hyperparameters") or {}),
    )
    return pd.DataFrame(
        [
            {
                "method": cell["method"],
                "seed": int(cell["seed"]),
                "timed_episodes": timed,
                "seconds_per_episode": seconds,
                "robot_steps_per_s": config.robot_steps_per_episode / seconds,
                **config_columns(config),
            }
        ]
    )
