"""The certified bound of every evaluated episode, shared by the runners that evaluate."""

from __future__ import annotations

import functools
import json

import pandas as pd

from suite.bounds import upper_bound
from suite.env import EnvConfig
from suite.env.env import prior_of


def bound_world(config: EnvConfig) -> EnvConfig:
    """The part of a world the certified bound reads (grid, prior, team, budget, reward): the
    learners' input and the start rule do not change it, so the cells of every method and input
    of one world, seed and episode share one bound."""
    return config.replace(obs_mode="paper", patch_radius=2, starts="random", start_seed=0)


@functools.lru_cache(maxsize=4096)
def _bound(world: EnvConfig, starts: tuple[tuple[int, int], ...]) -> float:
    """``upper_bound``, kept for the worker's later cells (a pure function of its arguments)."""
    return upper_bound(world, starts)


def with_bounds(rows: pd.DataFrame, config: EnvConfig) -> pd.DataFrame:
    """The certified bound of each episode's own start cells, the objective's ratio to it, and
    the prior's conditioning (``prior_cond``, cond Σ): near its ceiling λ_max/nugget the MI
    values are set mostly by the nugget."""
    values: list[float] = []
    world = bound_world(config)
    stage = ["train_episodes", "train_timesteps", "episode"]
    stage += ["decoding"] if "decoding" in rows else []
    for _, team in rows.groupby(stage, sort=False, dropna=False):
        starts = tuple((int(r), int(c)) for r, c in (json.loads(p)[0] for p in team["path"]))
        values += [_bound(world, starts)] * len(team)
    rows["upper_bound"] = values
    rows["optimality_ratio"] = rows["objective"] / rows["upper_bound"]
    rows["prior_cond"] = prior_of(config).condition_number
    return rows
