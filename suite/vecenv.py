"""The parameter-shared Stable-Baselines3 VecEnv: every robot of every world is one sub-env, its
observation the world's observation of the robot followed by its mean action and its admissible
moves (``suite.meanfield``); ``action_masks()`` gives those moves as sb3-contrib's MaskablePPO
reads them.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env.base_vec_env import (
    VecEnv,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)

from suite.env import EnvConfig, world_batch
from suite.env.config import require_int
from suite.env.rules import move_targets
from suite.meanfield import N_ACTIONS, MeanFieldConfig, learner_observations, observation_space


class MeanFieldVecEnv(VecEnv):
    """n_worlds worlds × n_robots robots as one SB3 VecEnv sharing one policy.

    Sub-env ``w * n_robots + i`` is robot i of world w; its observation is the world's observation of
    robot i followed by its mean action and its admissible moves. The worlds are one ``WorldBatch`` stepped together: on a
    dense grid with an exact MI reward their GP states are updated in one batched step
    (``VectorisedWorlds``, as MF-LSTM-DQN's collection does), otherwise env by env. All robots of
    all worlds end together at the budget: a termination (``done``, ``TimeLimit.truncated =
    False``, so no learner bootstraps from the ``terminal_observation``, a state no robot acts in),
    and the worlds reset in the same step, as SB3's DummyVecEnv does; the info of each world's
    first robot then carries the episode's ``"team_episode"`` record (team return and robot
    returns). ``seed(s)`` seeds world w with ``s + w * n_robots`` at the next ``reset()``.
    Attributes and methods (``get_attr``, ``env_method``) are those of the world an index belongs
    to (an ``InfoSamplingEnv``, or a ``WorldView`` of the batch); ``env_method`` calls each world
    once.

    :param config: the world.
    :param n_worlds: worlds stepped together (for throughput).
    :param meanfield: which robots the mean action averages over.
    :param vectorised: use the batched GP state (None: where the config allows it).
    """

    def __init__(
        self,
        config: EnvConfig,
        n_worlds: int = 1,
        meanfield: MeanFieldConfig | None = None,
        vectorised: bool | None = None,
    ) -> None:
        require_int("n_worlds", n_worlds, 1)
        self.config = config
        self.n_worlds = int(n_worlds)
        self.n_robots = config.n_robots
        self.meanfield = meanfield or MeanFieldConfig()
        self.batch = world_batch(config, self.n_worlds, vectorised)
        self.worlds = self.batch.views()
        self._obs = np.empty((self.n_worlds, self.n_robots, self.batch.obs_dim), np.float32)
        self._previous: np.ndarray | None = None
        self._actions: np.ndarray | None = None
        super().__init__(
            self.n_worlds * self.n_robots,
            observation_space(config),
            spaces.Discrete(N_ACTIONS),
        )

    # ------------------------------------------------------------------------------ VecEnv
    def reset(self) -> VecEnvObs:
        n = self.n_robots
        self._reset_worlds([self._seeds[w * n] for w in range(self.n_worlds)])
        self._reset_seeds()
        self._reset_options()
        return self._batch_obs()

    def _start_worlds(self, seeds: list[int | None]) -> np.ndarray:
        """Start every world's episode (a hook for a VecEnv that places its starts); the
        worlds' observations."""
        return self.batch.reset(seeds)

    def _reset_worlds(self, seeds: list[int | None]) -> None:
        self._obs = self._start_worlds(seeds)
        self._previous = None
        for j, info in enumerate(self._cell_infos()):
            self.reset_infos[j] = info

    def _cell_infos(self, **extra: Any) -> list[dict[str, Any]]:
        cells = self.batch.positions.reshape(-1, 2).tolist()
        return [{"cell": (r, c), **extra} for r, c in cells]

    def _batch_obs(self) -> np.ndarray:
        """(E·n, d + 16): each robot's observation, its mean action and its admissible moves."""
        e, n = self.n_worlds, self.n_robots
        positions = self.batch.positions
        if self._previous is None:
            meanact = np.zeros((e, n, N_ACTIONS), np.float32)
        else:
            meanact = self.meanfield.of_actions(self._previous, positions)
        return learner_observations(self.config, self._obs, meanact, positions).reshape(e * n, -1)

    def action_masks(self) -> np.ndarray:
        """(E·n, 8) bool: each sub-env's admissible moves now (the on-grid king moves), as
        sb3-contrib's ``MaskablePPO`` reads them."""
        return move_targets(self.config, self.batch.positions)[1].reshape(self.num_envs, -1)

    def step_async(self, actions: np.ndarray) -> None:
        actions = np.asarray(actions).reshape(-1)
        if actions.shape != (self.num_envs,):
            raise ValueError(
                f"actions must hold one action per sub-env ({self.num_envs}), got shape {actions.shape}"
            )
        if actions.dtype.kind not in "iu" or actions.min() < 0 or actions.max() >= N_ACTIONS:
            raise ValueError(
                f"actions must be integers in [0, {N_ACTIONS - 1}] (N, NE, E, SE, S, SW, W, NW), "
                f"got {actions.tolist()}"
            )
        self._actions = actions.astype(np.int64)

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise ValueError("step_wait called before step_async")
        e, n = self.n_worlds, self.n_robots
        team = self._actions.reshape(e, n)
        self._obs, rewards, done = self.batch.step(team)
        self._previous = team
        obs_out = self._batch_obs()
        infos = self._cell_infos(**{"TimeLimit.truncated": False})  # the budget's end terminates
        if done:
            returns = self.batch.returns()
            for j in range(e * n):
                infos[j]["terminal_observation"] = obs_out[j]
            for w in range(e):  # one record per world episode (suite.methods.callbacks reads it)
                infos[w * n]["team_episode"] = {
                    "team_return": float(returns[w].sum()),
                    "robot_returns": returns[w].astype(float).tolist(),
                }
            self._reset_worlds([None] * e)
            obs_out = self._batch_obs()
        self._actions = None
        return obs_out, rewards.reshape(-1).astype(np.float32), np.full(e * n, done), infos

    def take(self, worlds: Sequence[int] | np.ndarray) -> MeanFieldVecEnv:
        """A new VecEnv whose world j is a copy of this one's world ``worlds[j]`` in the middle of
        its episode, with the same observations and mean actions (``VectorisedWorlds.take``):
        the copies a planner completes the episode in, move by candidate move. Needs the
        vectorised batch; this VecEnv is unchanged."""
        if not self.batch.vectorised:
            raise ValueError(
                "take needs the vectorised batch (a dense grid, reward mi_gain or eq4)"
            )
        if self._actions is not None:
            raise ValueError("take: a step is pending (step_async without step_wait)")
        worlds = np.asarray(worlds, dtype=np.intp)
        batch = self.batch.take(worlds)  # type: ignore[attr-defined]  # checks the indices
        new = object.__new__(MeanFieldVecEnv)  # a plain one: a subclass may place its starts
        new.__dict__.update(self.__dict__)
        new.batch, new.worlds, new.n_worlds = batch, batch.views(), len(worlds)
        new._obs = self._obs[worlds]
        new._previous = None if self._previous is None else self._previous[worlds]
        new.num_envs = new.n_worlds * self.n_robots
        new.reset_infos = [{} for _ in range(new.num_envs)]
        new._seeds = [None] * new.num_envs
        new._options = [{} for _ in range(new.num_envs)]
        return new

    def close(self) -> None:
        for world in self.worlds:
            world.close()

    # --------------------------------------------------------------------------- attributes
    def _world_indices(self, indices: VecEnvIndices) -> list[int]:
        if indices is None:
            idx = list(range(self.num_envs))
        elif isinstance(indices, (int, np.integer)):
            idx = [int(indices)]
        else:
            idx = [int(i) for i in indices]
        for i in idx:
            if not 0 <= i < self.num_envs:
                raise ValueError(f"indices must be in [0, {self.num_envs - 1}], got {i}")
        return [i // self.n_robots for i in idx]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(self.worlds[w], attr_name) for w in self._world_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        for w in dict.fromkeys(self._world_indices(indices)):
            setattr(self.worlds[w], attr_name, value)

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        worlds = self._world_indices(indices)
        results = {
            w: getattr(self.worlds[w], method_name)(*method_args, **method_kwargs)
            for w in dict.fromkeys(worlds)
        }
        return [results[w] for w in worlds]

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        return [False for _ in self._world_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [world.render() for world in self.worlds]
