"""A ``protocol`` cell: the paper's protocol for one method (its training episodes, whose best is
its final solution, then its evaluation episodes)."""

from __future__ import annotations

from typing import Any

import pandas as pd

from suite.env import EnvConfig
from suite.episodes import evaluate, play_baseline
from suite.methods import METHODS, Budget, learner
from suite.methods.base import exploration_rate
from suite.methods.callbacks import EpisodeLog
from suite.schema import config_columns
from suite.seeding import training_episode_seeds


def exploration_schedule(hyperparameters: dict[str, Any], episodes: int) -> list[float]:
    """ε of each of a run's ``episodes`` training episodes under an ε-greedy learner's linear
    schedule (``exploration_initial_eps`` to ``exploration_final_eps`` over
    ``exploration_fraction`` of the run), the episode's place in the run taken as its progress."""
    return [exploration_rate(hyperparameters, k / episodes) for k in range(int(episodes))]


def run(cell: dict[str, Any]) -> pd.DataFrame:
    """The paper's protocol, one method: ``phase = "training"`` rows, one per training episode
    (the learner's own, or a baseline's on the learner's start sets in the same order, a method
    that ``explores`` with the learner's ε), whose best is the method's final solution; then
    ``phase = "evaluation"`` rows, one per evaluation episode (the learner's greedy policy, or
    the baseline) on the study's evaluation episodes."""
    config = EnvConfig.from_dict(cell["world"])
    method, seed, n = cell["method"], int(cell["seed"]), int(cell["train_episodes"])
    hyper = dict(cell.get("hyperparameters") or {})
    if METHODS[method].learns:
        log = EpisodeLog()
        acting: Any = learner(method).train(
            config, Budget(episodes=n), seed=seed, hyperparameters=hyper, callback=log
        )
        training = [(r["episode"] - 1, r["team_return"], r["epsilon"]) for r in log.episodes]
    else:
        epsilons = exploration_schedule(hyper, n) if METHODS[method].explores else None
        played = play_baseline(config, method, training_episode_seeds(seed, n), epsilons)
        training = [
            (k, team, None if epsilons is None else epsilons[k])
            for k, (team, _) in enumerate(played)
        ]
        acting = method
    columns = config_columns(config)
    common = {"method": method, "seed": seed, "start_rule": cell["start_rule"], **columns}
    rows = [
        {**common, "phase": "training", "episode": k, "team_return": value, "epsilon": eps}
        for k, value, eps in training
    ]
    found = evaluate(config, acting, int(cell["episodes"]), seed)
    for episode, team in found.groupby("episode", sort=True):
        rows.append(
            {
                **common,
                "phase": "evaluation",
                "episode": int(episode),
                "team_return": float(team["team_return"].iloc[0]),
                "objective": float(team["objective"].iloc[0]),
                "epsilon": None,
            }
        )
    return pd.DataFrame(rows)
