"""A ``convergence`` cell: one training run of a learner, a row per robot of each training
episode (its return, the team's, ε)."""

from __future__ import annotations

from typing import Any

import pandas as pd

from suite.env import EnvConfig
from suite.methods import Budget, learner
from suite.methods.callbacks import EpisodeLog
from suite.schema import config_columns


def run(cell: dict[str, Any]) -> pd.DataFrame:
    """The rows of a ``convergence`` cell."""
    config = EnvConfig.from_dict(cell["world"])
    log = EpisodeLog()
    learner(cell.get("method", "mf_lstm_dqn")).train(
        config,
        Budget(episodes=int(cell["train_episodes"])),
        seed=int(cell["seed"]),
        hyperparameters=dict(cell.get("hyperparameters") or {}),
        callback=log,
    )
    columns = config_columns(config)
    rows = [
        {
            "method": cell.get("method", "mf_lstm_dqn"),
            "seed": int(cell["seed"]),
            "episode": info["episode"],
            "robot": robot,
            "robot_return": value,
            "team_return": info["team_return"],
            "epsilon": info["epsilon"],
            **columns,
        }
        for info in log.episodes
        for robot, value in enumerate(info["robot_returns"])
    ]
    return pd.DataFrame(rows)
