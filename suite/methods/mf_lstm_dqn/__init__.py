"""The paper's learner as a registered method: ``mf_lstm_dqn``."""

from __future__ import annotations

import os
from dataclasses import asdict
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from suite.env import EnvConfig, InfoSamplingEnv
from suite.env.rules import draw_starts
from suite.io import write_json_atomic
from suite.looks import Family
from suite.meanfield import MeanFieldConfig
from suite.methods.base import Budget, register
from suite.methods.mf_lstm_dqn.algorithm import MFLSTMDQN, Hyperparameters, seconds_per_episode
from suite.methods.sb3_common import (
    CONFIG_FILE,
    MODEL_FILE,
    SB3Learner,
    check_world,
)
from suite.seeding import world_rng

__all__ = ["MFLSTMDQN", "Hyperparameters", "MFLSTMDQNMethod"]

SOLUTIONS = ("policy", "best_episode")


@register
class MFLSTMDQNMethod(SB3Learner):
    """MF-LSTM-DQN acting as a team: the greedy recurrent policy, or the stored best episode.

    One recurrent Q-network per robot by default (the paper's Qⁱ); ``shared = true`` is the
    variant with one network for every robot (it acts for other team sizes). Its rows say which
    (``networks``), and so do their labels (", shared network").

    :param solution: ``"policy"`` (greedy actions of the trained network) or ``"best_episode"``
        (replay the actions of the training episode with the highest team return; needs the same
        start cells, i.e. ``starts="fixed"`` or explicit starts).
    """

    name = "mf_lstm_dqn"
    display = "MF-LSTM-DQN"
    style = Family("#0072B2", "#56B4E9", "o")  # blue, sky blue
    summary = (
        "mean-field LSTM-DQN (Said et al. 2021): recurrent Q-learning on (location, mean action)"
    )
    stores_solution = True
    trains_in = "episodes"
    algorithm = MFLSTMDQN  # type: ignore[assignment]
    n_worlds = 16
    #: the defaults, read from ``Hyperparameters`` (where each is defined and documented)
    hyperparameters: ClassVar[dict[str, Any]] = asdict(Hyperparameters())

    @classmethod
    def moves_to_other_teams(cls, hyperparameters: dict[str, Any]) -> str | None:
        if {**cls.hyperparameters, **hyperparameters}["shared"]:
            return None
        return (
            "one network per robot (the default) acts only for the team it was trained with; "
            "give it shared = true"
        )

    @classmethod
    def row_columns(cls, hyperparameters: dict[str, Any]) -> dict[str, Any]:
        """``networks``: ``"per robot"`` (the paper's Qⁱ, the default) or ``"shared"``."""
        shared = {**cls.hyperparameters, **hyperparameters}["shared"]
        return {"networks": "shared" if shared else "per robot"}

    def __init__(
        self,
        config: EnvConfig,
        model: Any = None,
        meanfield: MeanFieldConfig | None = None,
        deterministic: bool = True,
        info: dict[str, Any] | None = None,
        solution: str = "policy",
    ) -> None:
        if solution not in SOLUTIONS:
            raise ValueError(f"solution must be one of {SOLUTIONS}, got {solution!r}")
        super().__init__(
            config, model, meanfield or getattr(model, "meanfield", None), deterministic, info
        )
        self.solution = solution
        if solution == "best_episode":
            best = model.best_episode
            if best is None:
                raise ValueError("solution: the model has no stored episode (it was never trained)")
            if config.starts == "random":
                raise ValueError(
                    "solution: 'best_episode' replays fixed paths and needs the start cells they "
                    "began from; use starts='fixed' or explicit starts"
                )
            steps, robots = len(best["actions"]), len(best["actions"][0])
            trained = getattr(model, "config", None)
            grid = (trained.height, trained.width) if trained is not None else None
            if (steps, robots) != (config.budget_moves, config.n_robots) or (
                grid is not None and grid != (config.height, config.width)
            ):
                raise ValueError(
                    f"solution: the stored episode is {robots} robots × {steps} moves"
                    f"{f' on {grid[0]}×{grid[1]}' if grid else ''}; this world is "
                    f"{config.n_robots} robots × {config.budget_moves} moves on "
                    f"{config.height}×{config.width}: 'best_episode' needs the same world"
                )
            # fixed or explicit starts are known now: refuse other start cells before any work
            starts = np.stack(np.divmod(draw_starts(config, world_rng(0)), config.width), axis=1)
            if starts.tolist() != best["start_cells"]:
                raise ValueError(
                    f"solution: the stored episode starts from {best['start_cells']}, this world "
                    f"from {starts.tolist()} (start_seed={config.start_seed}); 'best_episode' "
                    "needs the same start cells (the training's --start-seed or --starts)"
                )
        self._t = 0

    def reset(self, env: InfoSamplingEnv, rng: np.random.Generator) -> None:
        super().reset(env, rng)
        self._t = 0
        if self.solution == "best_episode":
            best = self.model.best_episode
            starts = [list(c) for c in env.start_cells]
            if starts != best["start_cells"] or env.n_robots != len(starts):
                raise ValueError(
                    f"solution: the stored episode starts from {best['start_cells']}, this episode "
                    f"from {starts}; 'best_episode' needs the same start cells"
                )

    def act(self, env: InfoSamplingEnv, observations: dict[str, np.ndarray]) -> dict[str, int]:
        if self.solution == "policy":
            return super().act(env, observations)
        step = self.model.best_episode["actions"][self._t]
        self._t += 1
        return {agent: int(a) for agent, a in zip(env.possible_agents, step)}

    @classmethod
    def _fit(
        cls,
        config: EnvConfig,
        budget: Budget,
        seed: int,
        params: dict[str, Any],
        meanfield: MeanFieldConfig,
        n_worlds: int,
        tensorboard_log: str | None,
        callbacks: list[BaseCallback],
        progress_bar: bool,
        checkpoints: tuple[int, ...],
    ) -> tuple[Any, dict[int, Any], dict[str, Any]]:
        """MF-LSTM-DQN trains whole team episodes: ``budget`` in episodes (robot-steps rounded up
        to whole episodes), checkpoints at episode counts."""
        model = MFLSTMDQN(
            config,
            Hyperparameters(**params),
            n_worlds=n_worlds,
            meanfield=meanfield,
            seed=seed,
            tensorboard_log=tensorboard_log,
        )
        episodes = budget.to_episodes(config)
        marks = tuple(budget.to_episodes(config, c) for c in checkpoints)
        model.learn(episodes, callback=callbacks, progress_bar=progress_bar, checkpoints=marks)
        best = model.best_episode
        extra = {
            "episodes": episodes,
            "best_episode": {k: best[k] for k in ("episode", "team_return", "objective")}
            if best
            else None,
        }
        return model, dict(zip(checkpoints, marks)), extra

    def at_checkpoint(self, point: int) -> MFLSTMDQNMethod:
        """The same run's policy as it was at checkpoint ``point`` (in the budget's unit)."""
        episodes = self._snapshots.get(point, point)
        return type(self)(
            self.config,
            model=self.model.at_checkpoint(episodes),
            deterministic=self.deterministic,
            info=self.info,
            solution=self.solution,
        )

    def save(self, out_dir: str | os.PathLike) -> Path:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        path: Path = self.model.save(out / MODEL_FILE)
        write_json_atomic(out / CONFIG_FILE, self.info)
        return path

    @classmethod
    def seconds_per_episode(
        cls,
        config: EnvConfig,
        warmup_episodes: int,
        timed_episodes: int,
        seed: int = 0,
        hyperparameters: dict[str, Any] | None = None,
    ) -> float:
        """Wall seconds per training episode (the paper's Fig. 3): ``seconds_per_episode`` of
        ``suite.methods.mf_lstm_dqn.algorithm``."""
        return seconds_per_episode(config, warmup_episodes, timed_episodes, seed, hyperparameters)

    @classmethod
    def load(
        cls, path: str | os.PathLike, config: EnvConfig, solution: str = "policy"
    ) -> MFLSTMDQNMethod:
        model = MFLSTMDQN.load(path)
        check_world(model.config.to_dict(), config, Path(path))
        return cls(config, model=model, meanfield=model.meanfield, solution=solution)
