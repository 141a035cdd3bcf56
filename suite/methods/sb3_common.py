"""Shared machinery of the Stable-Baselines3 / sb3-contrib learners.

One policy is trained over a ``MeanFieldVecEnv`` (parameter sharing: every robot of every world is a
sub-env of one VecEnv); at evaluation the same policy acts for each robot of the team from the
robot's observation plus its mean action, threading LSTM states and episode starts.
"""

from __future__ import annotations

import copy
import io
import json
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.save_util import load_from_zip_file
from stable_baselines3.common.vec_env import VecMonitor

from suite.env import EnvConfig, InfoSamplingEnv
from suite.env.config import require_int
from suite.env.inputs import obs_mode
from suite.io import atomic_path, write_json_atomic
from suite.meanfield import (
    MeanFieldConfig,
    MeanFieldObservation,
    observation_space,
)
from suite.methods.base import Budget, BudgetLike, Learner
from suite.methods.callbacks import KeepPolicy, TeamReturnLogger
from suite.provenance import now, provenance
from suite.vecenv import MeanFieldVecEnv

MODEL_FILE = "model.zip"
CONFIG_FILE = "config.json"


class SB3Learner(Learner):
    """A learner trained by an SB3-style algorithm over the mean-field VecEnv.

    Subclasses set ``name``, ``algorithm``, ``policy`` and ``hyperparameters`` (the defaults, in one
    readable dict) and ``n_worlds`` (worlds stepped together while training).

    :param config: the world the method acts in.
    :param model: the trained algorithm.
    :param meanfield: the mean-action options it was trained with.
    :param deterministic: act greedily (default) or sample from the policy.
    """

    algorithm: ClassVar[type[BaseAlgorithm]]
    policy: ClassVar[str | type[BasePolicy]] = "MlpPolicy"
    hyperparameters: ClassVar[dict[str, Any]] = {}
    n_worlds: ClassVar[int] = 4
    #: hyperparameters of the learner itself, not the algorithm's (``_warm_start`` takes them)
    own_options: ClassVar[tuple[str, ...]] = ()

    def __init__(
        self,
        config: EnvConfig,
        model: BaseAlgorithm | None = None,
        meanfield: MeanFieldConfig | None = None,
        deterministic: bool = True,
        info: dict[str, Any] | None = None,
    ) -> None:
        super().__init__(config)
        if model is None:
            raise ValueError(f"method {self.name!r} learns: train it or load it with --model")
        self.model: Any = model  # an SB3 algorithm, or anything with its predict/save/load
        self.meanfield = meanfield or MeanFieldConfig()
        self.deterministic = deterministic
        self.info = info or {}
        want = model.observation_space.shape
        have = observation_space(config).shape
        if want != have:
            raise ValueError(
                f"model: trained on observations of shape {want}, but this world gives {have} "
                f"(obs_mode={config.obs_mode!r}, {config.height}×{config.width}); evaluate on a "
                "world with the same obs_mode (and grid, for obs_mode='global')"
            )
        self._observe = MeanFieldObservation(self.meanfield)
        #: policy weights kept at the checkpoints of training (``at_checkpoint``)
        self._snapshots: dict[int, Any] = {}
        self._state: Any = None
        self._episode_start = np.ones(config.n_robots, dtype=bool)

    # ------------------------------------------------------------------------------ acting
    def reset(self, env: InfoSamplingEnv, rng: np.random.Generator) -> None:
        super().reset(env, rng)
        self._observe.reset()
        self._state = None
        self._episode_start = np.ones(env.n_robots, dtype=bool)

    def act(self, env: InfoSamplingEnv, observations: dict[str, np.ndarray]) -> dict[str, int]:
        batch = self._observe(env, observations)
        actions, self._state = self.model.predict(
            batch,
            state=self._state,
            episode_start=self._episode_start,
            deterministic=self.deterministic,
        )
        self._episode_start = np.zeros(env.n_robots, dtype=bool)
        actions = np.asarray(actions, dtype=np.int64).reshape(-1)
        self._observe.record(actions)
        return {agent: int(a) for agent, a in zip(env.possible_agents, actions)}

    # ----------------------------------------------------------------------------- training
    @classmethod
    def resolve_hyperparameters(cls, hyperparameters: dict[str, Any] | None) -> dict[str, Any]:
        """The defaults with ``hyperparameters`` over them (a deep copy: SB3 adds entries to
        ``policy_kwargs`` in place); an unknown name is an error listing the allowed ones."""
        unknown = set(hyperparameters or {}) - set(cls.hyperparameters)
        if unknown:
            raise ValueError(
                f"hyperparameters {sorted(unknown)} are not options of {cls.name!r}; "
                f"allowed: {sorted(cls.hyperparameters)}"
            )
        return copy.deepcopy({**cls.hyperparameters, **(hyperparameters or {})})

    @classmethod
    def train(
        cls,
        config: EnvConfig,
        budget: BudgetLike,
        seed: int,
        out_dir: str | os.PathLike | None = None,
        progress_bar: bool = False,
        hyperparameters: dict[str, Any] | None = None,
        meanfield: MeanFieldConfig | None = None,
        n_worlds: int | None = None,
        callback: BaseCallback | list[BaseCallback] | None = None,
        checkpoints: Sequence[int] = (),
    ) -> SB3Learner:
        """Train a new policy in ``config``'s world and, with ``out_dir``, save it there.

        The one contract of every learner (``Budget``: robot-steps or episodes; SB3 callbacks;
        ``rollout/team_return_mean`` logged for TensorBoard).

        :param budget: a ``Budget``, an int (robot-steps) or ``{"episodes": E}``.
        :param seed: seed of the worlds, the exploration and the network.
        :param out_dir: folder for ``model.zip``, ``config.json`` and ``tensorboard/`` (None: keep
            nothing on disk).
        :param hyperparameters: options over the learner's defaults (``cls.hyperparameters``).
        :param meanfield: which robots the mean action averages over.
        :param n_worlds: worlds stepped together (default: the learner's).
        :param callback: SB3 callbacks, called as SB3 calls them (``suite.methods.callbacks``
            reads the team-episode records of the step infos).
        :param checkpoints: points of the budget (in its unit) at which to keep the policy, the
            first step at or after each (``at_checkpoint``).
        """
        budget = Budget.of(budget)
        require_int("seed", seed, 0)
        cls.check_input(config)
        kept = tuple(sorted({int(c) for c in checkpoints}))
        for c in kept:
            if not 1 <= c <= budget.value:
                raise ValueError(
                    f"checkpoints must lie in [1, {budget.value}] ({budget.unit} of the budget), "
                    f"got {c}"
                )
        params = cls.resolve_hyperparameters(hyperparameters)
        meanfield = meanfield or MeanFieldConfig()
        worlds = n_worlds or cls.n_worlds
        require_int("n_worlds", worlds, 1)
        tb = str(Path(out_dir) / "tensorboard") if out_dir is not None else None
        callbacks = [TeamReturnLogger()] + (
            []
            if callback is None
            else [callback]
            if isinstance(callback, BaseCallback)
            else list(callback)
        )
        started, start = now(), time.perf_counter()
        model, snapshots, extra = cls._fit(
            config, budget, seed, params, meanfield, worlds, tb, callbacks, progress_bar, kept
        )
        info = {
            "method": cls.name,
            "world": config.to_dict(),
            "meanfield": meanfield.to_dict(),
            "hyperparameters": _jsonable(params),
            "budget": budget.to_dict(),
            # learners train whole rollouts or episodes: what was done, and what was asked
            "timesteps": int(model.num_timesteps),
            "timesteps_requested": budget.to_robot_steps(config),
            "seed": int(seed),
            "n_worlds": worlds,
            **extra,
            "provenance": provenance(started, time.perf_counter() - start),
        }
        learner = cls(config, model=model, meanfield=meanfield, info=info)
        learner._snapshots = snapshots
        if out_dir is not None:
            learner.save(out_dir)
        return learner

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
        """Build and train the algorithm; (model, {checkpoint: weights}, extra config.json
        entries). SB3 learners train ``budget`` in robot-steps."""
        params = cls._algorithm_kwargs(config, dict(params))
        own = {k: params.pop(k) for k in cls.own_options if k in params}
        inner = cls._make_venv(config, n_worlds, meanfield)
        venv = VecMonitor(inner)
        venv.seed(seed)
        model = cls.algorithm(
            cls.policy,
            venv,
            seed=seed,
            device="cpu",
            verbose=0,
            tensorboard_log=tensorboard_log,
            **params,
        )
        if (
            tensorboard_log is None
        ):  # SB3's default logger makes an SB3-<date> folder in the temp dir
            model.set_logger(Logger(folder=None, output_formats=[]))
        extra = cls._warm_start(model, inner, own, seed)
        keep = KeepPolicy({c: budget.to_robot_steps(config, c) for c in checkpoints})
        model.learn(
            total_timesteps=budget.to_robot_steps(config),
            callback=CallbackList([*callbacks, keep]),
            progress_bar=progress_bar,
        )
        return model, keep.kept, extra

    @classmethod
    def _make_venv(
        cls, config: EnvConfig, n_worlds: int, meanfield: MeanFieldConfig
    ) -> MeanFieldVecEnv:
        """The VecEnv the learner trains in (a hook for one that starts its worlds otherwise)."""
        return MeanFieldVecEnv(config, n_worlds=n_worlds, meanfield=meanfield)

    @classmethod
    def _algorithm_kwargs(cls, config: EnvConfig, params: dict[str, Any]) -> dict[str, Any]:
        """The algorithm's keyword arguments from the resolved hyperparameters (a hook for what
        depends on the world, such as where in the observation a policy finds a feature)."""
        return params

    @classmethod
    def _warm_start(
        cls, model: Any, venv: MeanFieldVecEnv, options: dict[str, Any], seed: int
    ) -> dict[str, Any]:
        """Work on the fresh model before RL (none here); returns extra ``config.json``
        entries."""
        return {}

    def moved_to(self, config: EnvConfig) -> SB3Learner:
        """This trained policy acting in ``config``, another world of the same input (another
        team size, say: the transfer study); its observation must have the training's shape."""
        return type(self)(
            config,
            model=self.model,
            meanfield=self.meanfield,
            deterministic=self.deterministic,
            info=self.info,
        )

    def at_checkpoint(self, point: int) -> SB3Learner:
        """This run's policy as it was at checkpoint ``point`` (one of ``train``'s
        ``checkpoints``, in the budget's unit)."""
        snapshots = self._snapshots
        if point not in snapshots:
            raise ValueError(f"checkpoints: no policy kept at {point}; kept: {sorted(snapshots)}")
        buffer = io.BytesIO()  # a fresh model through SB3's own save/load (policies hold tensors
        self.model.save(buffer)  # that deepcopy refuses), then the kept weights
        buffer.seek(0)
        model = self.algorithm.load(buffer, device="cpu")
        model.policy.load_state_dict(snapshots[point])
        return type(self)(
            self.config,
            model=model,
            meanfield=self.meanfield,
            deterministic=self.deterministic,
            info=self.info,
        )

    def save(self, out_dir: str | os.PathLike) -> Path:
        """Write ``out_dir/model.zip`` and ``out_dir/config.json``; returns the model path."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        # the run's record inside the zip too (SB3 keeps a model's attributes in its data), so
        # that a model.zip copied alone is still self-describing
        self.model.suite_info = self.info
        with atomic_path(out / MODEL_FILE, suffix=".zip") as tmp:
            self.model.save(tmp)
        write_json_atomic(out / CONFIG_FILE, self.info)
        return out / MODEL_FILE

    @classmethod
    def load(
        cls, path: str | os.PathLike, config: EnvConfig, solution: str = "policy"
    ) -> SB3Learner:
        """Load ``model.zip`` to act in ``config``'s world. The run's record (method, world,
        mean-field options, hyperparameters) is read from inside the zip, so a model copied alone
        acts as it did; a model saved without it needs the ``config.json`` beside it."""
        if solution != "policy":
            raise ValueError(f"solution: method {cls.name!r} stores no solution to replay")
        path = Path(path)
        if path.is_dir():
            raise ValueError(
                f"model: {str(path)!r} is a folder; give the model file in it "
                f"({str(path / MODEL_FILE)!r})"
            )
        if not path.is_file():
            raise ValueError(f"model: no such file {str(path)!r}")
        try:  # the run's record: inside the zip (self-describing), else the config.json beside it
            data, _, _ = load_from_zip_file(str(path), device="cpu", load_data=True)
        except Exception as err:  # SB3 raises many kinds for a file that is not its model
            raise ValueError(
                f"model: {str(path)!r} is not a {cls.name} model ({type(err).__name__}: {err})"
            ) from None
        info = (data or {}).get("suite_info")
        meta = path.with_name(CONFIG_FILE)
        if not isinstance(info, dict):
            if not meta.is_file():
                raise ValueError(
                    f"model: {str(path)!r} carries no record of its training (a model saved "
                    f"before models described themselves) and has no {CONFIG_FILE} beside it: "
                    "its mean-field options and world are unknown; put its config.json beside it"
                )
            info = json.loads(meta.read_text())
        if info.get("method", cls.name) != cls.name:
            raise ValueError(
                f"model: {str(path)!r} was trained by {info['method']!r}, not {cls.name!r}"
            )
        check_world(info.get("world"), config, path)
        meanfield = MeanFieldConfig.from_dict(info.get("meanfield", {}))
        try:
            model = cls.algorithm.load(str(path), device="cpu")
        except Exception as err:  # SB3 raises many kinds for a file that is not its model
            raise ValueError(
                f"model: {str(path)!r} is not a {cls.name} model ({type(err).__name__}: {err})"
            ) from None
        return cls(config, model=model, meanfield=meanfield, info=info)


def check_world(trained: dict[str, Any] | None, config: EnvConfig, path: Path) -> None:
    """Refuse to act in a world whose observations mean something else than in training: another
    input, patch size, or (global observations, which are a map) another grid."""
    if not trained:
        return
    was = EnvConfig.from_dict(trained)
    patches = obs_mode(config.obs_mode).patches
    if was.obs_mode != config.obs_mode or (patches and was.patch_radius != config.patch_radius):
        radius = obs_mode(was.obs_mode).patches
        raise ValueError(
            f"model: {str(path)!r} was trained with obs_mode={was.obs_mode!r}"
            f"{f', patch_radius={was.patch_radius}' if radius else ''}; this "
            f"world has obs_mode={config.obs_mode!r}"
            f"{f', patch_radius={config.patch_radius}' if patches else ''}"
        )
    if obs_mode(config.obs_mode).global_map and (was.height, was.width) != (
        config.height,
        config.width,
    ):
        raise ValueError(
            f"model: {str(path)!r} sees a global map of {was.height}×{was.width} cells; this "
            f"world is {config.height}×{config.width} (a global-observation model acts only on "
            "its own grid)"
        )


def _jsonable(params: dict[str, Any]) -> dict[str, Any]:
    return {
        k: v if isinstance(v, (int, float, str, bool, type(None), list, dict)) else repr(v)
        for k, v in params.items()
    }
