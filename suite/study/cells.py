"""Running one cell of a study: a pure function of the cell, so any executor gives the same rows."""

from __future__ import annotations

import functools
import json
import time
from typing import Any

import pandas as pd

from suite.bounds import upper_bound
from suite.env import EnvConfig
from suite.env.env import prior_of
from suite.episodes import evaluate, play_baseline
from suite.meanfield import MeanFieldConfig
from suite.methods import METHODS, Budget, learner, make
from suite.methods.base import exploration_rate
from suite.methods.callbacks import EpisodeLog
from suite.methods.symmetry import decoded
from suite.schema import config_columns
from suite.seeding import training_episode_seeds
from suite.study.keys import cell_key


def run_cell(cell: dict[str, Any]) -> tuple[str, pd.DataFrame, float]:
    """(key, rows, wall seconds) of one cell; called in worker processes."""
    from suite.threads import limit_threads

    limit_threads()
    key = cell_key(cell)  # before any work: nothing a run does can change it
    start = time.perf_counter()
    config = EnvConfig.from_dict(cell["world"])
    kind = cell["kind"]
    if kind == "evaluate":
        rows = _evaluate_cell(cell, config)
    elif kind == "convergence":
        rows = _convergence_cell(cell, config)
    elif kind == "scaling":
        rows = _scaling_cell(cell, config)
    elif kind == "protocol":
        rows = _protocol_cell(cell, config)
    else:
        raise ValueError(f"kind must be evaluate, convergence, scaling or protocol, got {kind!r}")
    rows.insert(0, "cell", key)
    rows.insert(0, "study", cell["study"])
    return key, rows, time.perf_counter() - start


def _evaluate_cell(cell: dict[str, Any], config: EnvConfig) -> pd.DataFrame:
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
        return _with_bounds(played(method, extra), config)
    assert train is not None
    cls = learner(method)
    budget = Budget.of({k: v for k, v in train.items() if k in ("episodes", "timesteps")})
    marks = sorted(int(c) for c in train.get("checkpoints", []) if int(c) < budget.value)
    start = time.perf_counter()
    policy = cls.train(
        config,
        budget,
        seed=seed,
        hyperparameters=cell.get("hyperparameters") or {},
        meanfield=MeanFieldConfig.from_dict(cell.get("meanfield", {})),
        checkpoints=marks,
    )
    seconds = time.perf_counter() - start

    def trained(point: int) -> dict[str, Any]:  # the columns saying how the policy was trained
        return {
            "train_episodes": point if budget.unit == "episodes" else None,
            "train_timesteps": budget.to_robot_steps(config, point),
            "train_seconds": seconds,
            **cls.row_columns(cell.get("hyperparameters") or {}),
            **({"variant": cell["variant"]} if "variant" in cell else {}),
        }

    frames = []
    for mark in [*marks, None]:  # each kept stage, then the trained policy
        acting = policy if mark is None else policy.at_checkpoint(mark)
        extra = trained(budget.value if mark is None else mark)
        frames.append(played(acting, extra))
    rows = _with_bounds(pd.concat(frames, ignore_index=True), config)
    moved = []
    for m in cell.get("transfer_to", []):  # the trained policy with other team sizes
        there = config.replace(n_robots=int(m))
        extra = {**trained(budget.value), "train_robots": config.n_robots}
        found = played(policy.moved_to(there), extra, there)
        moved.append(_with_bounds(found, there))
    if moved:
        rows["train_robots"] = config.n_robots
        rows = pd.concat([rows, *moved], ignore_index=True)
    return rows


def bound_world(config: EnvConfig) -> EnvConfig:
    """The part of a world the certified bound reads (grid, prior, team, budget, reward): the
    learners' input and the start rule do not change it, so the cells of every method and input
    of one world, seed and episode share one bound."""
    return config.replace(obs_mode="paper", patch_radius=2, starts="random", start_seed=0)


@functools.lru_cache(maxsize=4096)
def _bound(world: EnvConfig, starts: tuple[tuple[int, int], ...]) -> float:
    """``upper_bound``, kept for the worker's later cells (a pure function of its arguments)."""
    return upper_bound(world, starts)


def _with_bounds(rows: pd.DataFrame, config: EnvConfig) -> pd.DataFrame:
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


def _convergence_cell(cell: dict[str, Any], config: EnvConfig) -> pd.DataFrame:
    method = cell.get("method", "mf_lstm_dqn")
    log = EpisodeLog()
    learner(method).train(
        config,
        Budget(episodes=int(cell["train_episodes"])),
        seed=int(cell["seed"]),
        hyperparameters=cell.get("hyperparameters") or {},
        callback=log,
    )
    columns = config_columns(config)
    rows = [
        {
            "method": method,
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


def _scaling_cell(cell: dict[str, Any], config: EnvConfig) -> pd.DataFrame:
    timed = int(cell["timed_episodes"])
    seconds = learner(cell["method"]).seconds_per_episode(
        config,
        int(cell["warmup_episodes"]),
        timed,
        seed=int(cell["seed"]),
        hyperparameters=cell.get("hyperparameters") or {},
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


def exploration_schedule(hyperparameters: dict[str, Any], episodes: int) -> list[float]:
    """ε of each of a run's ``episodes`` training episodes under an ε-greedy learner's linear
    schedule (``exploration_initial_eps`` to ``exploration_final_eps`` over
    ``exploration_fraction`` of the run), the episode's place in the run taken as its progress."""
    return [exploration_rate(hyperparameters, k / episodes) for k in range(int(episodes))]


def _protocol_cell(cell: dict[str, Any], config: EnvConfig) -> pd.DataFrame:
    """The paper's protocol, one method: ``phase = "training"`` rows, one per training episode
    (the learner's own, or a baseline's on the learner's start sets in the same order, SSPG
    exploring with the learner's ε), whose best is the method's final solution; then
    ``phase = "evaluation"`` rows, one per evaluation episode (the learner's greedy policy, SSPG,
    RW) on the study's evaluation episodes."""
    method, seed, n = cell["method"], int(cell["seed"]), int(cell["train_episodes"])
    hyper = cell.get("hyperparameters") or {}
    if METHODS[method].learns:
        log = EpisodeLog()
        acting: Any = learner(method).train(
            config, Budget(episodes=n), seed=seed, hyperparameters=hyper, callback=log
        )
        training = [(r["episode"] - 1, r["team_return"], r["epsilon"]) for r in log.episodes]
    else:
        epsilons = exploration_schedule(hyper, n) if method == "sspg" else None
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
