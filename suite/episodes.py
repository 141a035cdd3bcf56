"""Whole-team episodes on a fixed seed list shared by every method; tidy rows.

The library behind ``python -m suite.evaluate`` and every study cell: ``evaluate`` plays a method
(registered name or instance) as a team on ``suite.seeding.episode_seeds(seed, episodes)``, so
every method sees the same start cells episode by episode, and returns one row per episode ×
robot with the full EnvConfig in columns.
"""

from __future__ import annotations

import json
import time
from typing import Any

import pandas as pd
from tqdm import tqdm

from suite.env import EnvConfig, InfoSamplingEnv
from suite.methods import Method, make
from suite.schema import config_columns
from suite.seeding import episode_seeds, method_rng

__all__ = ["evaluate", "evaluation_seeds", "method_rng", "run_episode"]

#: the episode seeds of an evaluation seed (``suite.seeding.episode_seeds``)
evaluation_seeds = episode_seeds


def run_episode(env: InfoSamplingEnv, method: Method, episode_seed: int) -> dict[str, Any]:
    """One whole-team episode; returns per-robot returns, paths and the objective."""
    observations, _ = env.reset(seed=episode_seed)
    method.reset(env, method_rng(episode_seed))
    while env.agents:
        actions = method.act(env, observations)
        observations, _, _, _, _ = env.step(actions)
    return {
        "robot_returns": env.returns.copy(),
        "team_return": float(env.returns.sum()),
        "objective": env.objective(),
        "paths": [list(map(list, p)) for p in env.paths],
    }


def evaluate(
    config: EnvConfig,
    method: str | Method,
    episodes: int,
    seed: int,
    progress: bool = False,
    extra: dict[str, Any] | None = None,
) -> pd.DataFrame:
    """Evaluate a method as a team on ``evaluation_seeds(seed, episodes)``; tidy rows."""
    seeds = episode_seeds(seed, episodes)
    policy = make(method, config) if isinstance(method, str) else method
    env = InfoSamplingEnv(config)
    columns = config_columns(config)
    rows = []
    for episode, episode_seed in enumerate(tqdm(seeds, desc=policy.name, disable=not progress)):
        start = time.perf_counter()
        result = run_episode(env, policy, episode_seed)
        wall = time.perf_counter() - start
        for robot, robot_return in enumerate(result["robot_returns"]):
            rows.append(
                {
                    "method": policy.name,
                    "seed": seed,
                    "episode": episode,
                    "episode_seed": episode_seed,
                    "robot": robot,
                    "robot_return": float(robot_return),
                    "team_return": result["team_return"],
                    "objective": result["objective"],
                    "path": json.dumps(result["paths"][robot]),
                    "episode_seconds": wall,
                    **(extra or {}),
                    **columns,
                }
            )
    return pd.DataFrame(rows)
