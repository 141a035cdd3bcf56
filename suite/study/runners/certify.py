"""A ``certify`` cell: a certified bound (a method that ``certifies``, ``suite.methods.certified``)
of each of the cell's evaluation episodes, from the start cells every method of the same world,
seed and episode starts from; its rows hold no objective."""

from __future__ import annotations

import json
import time
from typing import Any

import numpy as np
import pandas as pd

from suite.env import EnvConfig, InfoSamplingEnv
from suite.methods import METHODS
from suite.schema import config_columns
from suite.seeding import episode_seeds
from suite.study.runners.bounds import bound_world, with_bounds


def run(cell: dict[str, Any]) -> pd.DataFrame:
    """The rows of a ``certify`` cell: one per robot and episode, as every method's rows are."""
    cls = METHODS[cell["method"]]
    if not getattr(cls, "certifies", False):
        raise ValueError(f"a certify cell needs a method that certifies a bound, got {cls.name!r}")
    config = EnvConfig.from_dict(cell["world"])
    world = bound_world(config)
    seed = int(cell["seed"])
    env = InfoSamplingEnv(config)
    columns = config_columns(config)
    rows = []
    for episode, episode_seed in enumerate(episode_seeds(seed, int(cell["episodes"]))):
        env.reset(seed=int(episode_seed))  # the start cells every method's episode starts from
        starts = [(int(r), int(c)) for r, c in (p[0] for p in env.paths)]
        start = time.perf_counter()
        values = cls.certify(world, starts)  # type: ignore[attr-defined]
        seconds = time.perf_counter() - start
        for robot, cell_ in enumerate(starts):
            rows.append(
                {
                    "method": cls.name,
                    "seed": seed,
                    "episode": episode,
                    "episode_seed": episode_seed,
                    "robot": robot,
                    "robot_return": np.nan,
                    "team_return": np.nan,
                    "objective": np.nan,
                    "path": json.dumps([list(cell_)]),
                    "episode_seconds": seconds,
                    "train_episodes": None,
                    "train_timesteps": None,
                    "train_seconds": 0.0,
                    **columns,
                    **{k: float(v) for k, v in values.items()},
                    "bound_seconds": seconds,
                }
            )
    return with_bounds(pd.DataFrame(rows), config)
