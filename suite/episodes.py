"""Whole-team episodes on a fixed seed list shared by every method; tidy rows.

The library behind ``python -m suite.evaluate`` and every study cell: ``evaluate`` plays a method
(registered name or instance) as a team on ``suite.seeding.episode_seeds(seed, episodes)``, so
every method sees the same start cells episode by episode, and returns one row per episode ×
robot with the full EnvConfig in columns.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator, Sequence
from typing import Any

import pandas as pd
from tqdm import tqdm

from suite.env import EnvConfig, InfoSamplingEnv
from suite.env.batch import VectorisedWorlds, can_vectorise
from suite.env.config import require_int
from suite.methods import METHODS, Method, make
from suite.schema import config_columns
from suite.seeding import episode_seeds, method_rng

__all__ = ["evaluate", "evaluation_seeds", "method_rng", "play_baseline", "run_episode"]

#: the baselines ``play_baseline`` plays on vectorised worlds, and the worlds it steps at once
BATCHED_BASELINES = ("sspg", "rw")
BASELINE_BATCH = 32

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
    # a wrapper that acts as a method (``suite.methods.symmetry.SymmetricDecoding``) plays alone
    together = getattr(policy, "episodes_together", lambda _: 1)(config)
    together = together if can_vectorise(config) else 1
    rows = []
    played = _played_together(config, policy, seeds, together) if together > 1 else None
    for episode, episode_seed in enumerate(tqdm(seeds, desc=policy.name, disable=not progress)):
        if played is None:
            start = time.perf_counter()
            result = run_episode(env, policy, episode_seed)
            wall = time.perf_counter() - start
        else:
            result, wall = next(played)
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


def _played_together(
    config: EnvConfig, policy: Method, seeds: Sequence[int], together: int
) -> Iterator[tuple[dict[str, Any], float]]:
    """``run_episode``'s results of ``seeds`` and each one's share of the wall time, the episodes
    played ``together`` at a time on vectorised worlds through ``policy.act_worlds`` (the same
    start cells, and world w drawing from ``method_rng(seeds[w])`` as its episode alone would)."""
    for first in range(0, len(seeds), together):
        chunk = [int(s) for s in seeds[first : first + together]]
        start = time.perf_counter()
        worlds = VectorisedWorlds(config, len(chunk))
        worlds.reset(chunk)
        rngs = [method_rng(s) for s in chunk]
        done = False
        while not done:
            _, _, done = worlds.step(policy.act_worlds(worlds, rngs))
        returns = worlds.returns()
        results = [
            {
                "robot_returns": returns[w].copy(),
                "team_return": float(returns[w].sum()),
                "objective": worlds.objective(w),
                "paths": [list(map(list, p)) for p in worlds.paths(w)],
            }
            for w in range(len(chunk))
        ]
        wall = (time.perf_counter() - start) / len(chunk)
        for result in results:
            yield result, wall


def play_baseline(
    config: EnvConfig,
    method: str,
    episode_seeds: Sequence[int],
    epsilons: Sequence[float] | None = None,
    batch: int = BASELINE_BATCH,
) -> list[tuple[float, float]]:
    """Each episode's (team return, objective) of the registered non-learning ``method`` on
    ``episode_seeds``, SSPG exploring with ``epsilons[k]`` in episode k (random ties, as the
    paper's SSPG): the episodes ``run_episode(env, make(method, config, epsilon=ε), seed)``
    plays, draw for draw. SSPG and RW (``BATCHED_BASELINES``) play ``batch`` episodes at once on
    vectorised worlds, with the same start cells and the same generator ``method_rng(seed)``
    consumed in the same order; another method, or a world the vectorised state cannot hold
    (``can_vectorise``), plays one episode at a time with ``run_episode``."""
    if method not in METHODS or METHODS[method].learns:
        baselines = sorted(m for m, cls in METHODS.items() if not cls.learns)
        raise ValueError(
            f"method must be a non-learning method, one of {baselines}, got {method!r}"
        )
    seeds = [int(s) for s in episode_seeds]
    eps = [0.0] * len(seeds) if epsilons is None else [float(e) for e in epsilons]
    if len(eps) != len(seeds):
        raise ValueError(f"epsilons must give one ε per episode ({len(seeds)}), got {len(eps)}")
    if method != "sspg" and any(eps):
        raise ValueError(f"epsilons: only SSPG explores, got ε > 0 for {method!r}")
    require_int("batch", batch, 1)
    if method not in BATCHED_BASELINES or not can_vectorise(config):
        env = InfoSamplingEnv(config)
        out = []
        for seed, e in zip(seeds, eps):
            policy = make(method, config, **({"epsilon": e} if method == "sspg" else {}))
            result = run_episode(env, policy, seed)
            out.append((result["team_return"], result["objective"]))
        return out
    out = []
    for first in range(0, len(seeds), int(batch)):
        chunk, chunk_eps = seeds[first : first + batch], eps[first : first + batch]
        out.extend(_play_batch(config, method, chunk, chunk_eps))
    return out


def _play_batch(
    config: EnvConfig, method: str, seeds: list[int], eps: list[float]
) -> list[tuple[float, float]]:
    worlds = VectorisedWorlds(config, len(seeds))
    worlds.reset(seeds)
    rngs = [method_rng(s) for s in seeds]
    policy = make(method, config)
    done = False
    while not done:  # the method's act_worlds: its act's draws, world by world
        if method == "sspg":  # each episode explores with its own ε
            actions = policy.act_worlds(worlds, rngs, epsilons=eps)  # type: ignore[call-arg]
        else:
            actions = policy.act_worlds(worlds, rngs)
        _, _, done = worlds.step(actions)
    team = worlds.returns().sum(axis=1)
    return [(float(team[w]), worlds.objective(w)) for w in range(len(seeds))]
