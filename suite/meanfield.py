"""The mean action (the paper's Eq. 6) and the parameter-shared Stable-Baselines3 VecEnv.

Robot i's mean action is the average of the one-hot actions of its neighbours N_i at the
previous timestep (zeros at the first, or when N_i is empty):

    ā_i = (1 / |N_i|) Σ_{j ∈ N_i} onehot(a_j),

N_i = every other robot (default), every robot including i (``include_self``, as in Yang et al.'s
reference code), or only those within Euclidean distance ``radius`` cells of robot i at the time of
the observation. Every learner uses ``mean_action`` and ``MeanFieldObservation``: one definition.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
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

from suite.env import MOVES, EnvConfig, InfoSamplingEnv
from suite.env.config import require_int

N_ACTIONS = len(MOVES)


@dataclass(frozen=True)
class MeanFieldConfig:
    """Which robots a robot's mean action averages over."""

    include_self: bool = False
    """Average the whole group, robot i included (Yang et al.'s code), instead of the others."""
    radius: float | None = None
    """Only robots within this Euclidean distance (cells); None = all robots."""

    def __post_init__(self) -> None:
        if not isinstance(self.include_self, bool):
            raise ValueError(f"include_self must be True or False, got {self.include_self!r}")
        if self.radius is not None and (
            isinstance(self.radius, bool)
            or not isinstance(self.radius, (int, float))
            or not np.isfinite(self.radius)
            or self.radius < 0
        ):
            raise ValueError(f"radius must be None or a finite number ≥ 0, got {self.radius!r}")


def mean_action(
    actions: np.ndarray | None,
    positions: np.ndarray,
    include_self: bool = False,
    radius: float | None = None,
) -> np.ndarray:
    """(n, 8) mean one-hot action of each robot's neighbours; zeros when ``actions`` is None."""
    if actions is None:
        return np.zeros((len(positions), N_ACTIONS))
    return mean_action_batch(np.asarray(actions)[None], positions[None], include_self, radius)[0]


def mean_action_batch(
    actions: np.ndarray,
    positions: np.ndarray,
    include_self: bool = False,
    radius: float | None = None,
) -> np.ndarray:
    """``mean_action`` for E worlds at once: actions (E, n), positions (E, n, 2) → (E, n, 8)."""
    actions = np.asarray(actions, dtype=np.intp)
    n_worlds, n = actions.shape
    onehot = np.zeros((n_worlds, n, N_ACTIONS))
    np.put_along_axis(onehot, actions[..., None], 1.0, axis=-1)
    if radius is None:
        weights = np.ones((1, n, n))
    else:
        d2 = np.sum((positions[:, :, None, :] - positions[:, None, :, :]) ** 2, axis=-1)
        weights = (d2 <= radius**2).astype(np.float64)
    if not include_self:
        weights = weights * (1.0 - np.eye(n))[None]
    counts = weights.sum(axis=-1, keepdims=True)
    total = weights @ onehot
    return np.divide(total, counts, out=np.zeros_like(total), where=counts > 0)


class MeanFieldObservation:
    """Builds each robot's observation: the env's observation followed by its mean action."""

    def __init__(self, meanfield: MeanFieldConfig | None = None) -> None:
        self.meanfield = meanfield or MeanFieldConfig()
        self.previous: np.ndarray | None = None

    def reset(self) -> None:
        self.previous = None

    def record(self, actions: Sequence[int] | np.ndarray) -> None:
        """The team's actions of the timestep just taken."""
        self.previous = np.asarray(actions, dtype=np.intp).copy()

    def __call__(
        self, env: InfoSamplingEnv, observations: dict[str, np.ndarray] | np.ndarray
    ) -> np.ndarray:
        """(n, obs_dim + 8) float32 batch, robots in index order, from the env's dict or array."""
        mf = mean_action(
            self.previous, env.positions, self.meanfield.include_self, self.meanfield.radius
        )
        if isinstance(observations, dict):
            observations = np.stack([observations[a] for a in env.possible_agents])
        return np.concatenate([observations, mf], axis=1).astype(np.float32)


def observation_space(config: EnvConfig) -> spaces.Box:
    """The robot observation space of a config, with the mean action appended."""
    env_space = InfoSamplingEnv(config).observation_space("robot_0")
    return spaces.Box(0.0, 1.0, shape=(env_space.shape[0] + N_ACTIONS,), dtype=np.float32)


class MeanFieldVecEnv(VecEnv):
    """n_worlds worlds × n_robots robots as one SB3 VecEnv sharing one policy.

    Sub-env ``w * n_robots + i`` is robot i of world w; its observation is the world's observation of
    robot i followed by its mean action. All robots of a world end together at the budget: a
    termination (``done``, ``TimeLimit.truncated = False``, so no learner bootstraps from the
    ``terminal_observation``, a state no robot acts in), and the world resets in the same step, as
    SB3's DummyVecEnv does. ``seed(s)`` seeds world w with ``s + w * n_robots`` at the next
    ``reset()``. Attributes and methods (``get_attr``, ``env_method``) are those of the world an index
    belongs to; ``env_method`` calls each world once.

    :param config: the world.
    :param n_worlds: worlds stepped together (for throughput).
    :param meanfield: which robots the mean action averages over.
    """

    def __init__(
        self, config: EnvConfig, n_worlds: int = 1, meanfield: MeanFieldConfig | None = None
    ) -> None:
        require_int("n_worlds", n_worlds, 1)
        self.config = config
        self.n_worlds = int(n_worlds)
        self.n_robots = config.n_robots
        self.meanfield = meanfield or MeanFieldConfig()
        self.worlds = [InfoSamplingEnv(config) for _ in range(self.n_worlds)]
        self._mf = [MeanFieldObservation(self.meanfield) for _ in self.worlds]
        self._obs: list[np.ndarray] = [np.empty(0) for _ in self.worlds]
        self._actions: np.ndarray | None = None
        super().__init__(
            self.n_worlds * self.n_robots,
            observation_space(config),
            spaces.Discrete(N_ACTIONS),
        )

    # ------------------------------------------------------------------------------ VecEnv
    def reset(self) -> VecEnvObs:
        for w in range(self.n_worlds):
            self._reset_world(w, self._seeds[w * self.n_robots])
        self._reset_seeds()
        self._reset_options()
        return self._batch()

    def _reset_world(self, w: int, seed: int | None) -> None:
        self._obs[w] = self.worlds[w].reset_team(seed)
        self._mf[w].reset()
        for i, info in enumerate(self._cell_infos(w)):
            self.reset_infos[w * self.n_robots + i] = info

    def _cell_infos(self, w: int) -> list[dict[str, Any]]:
        return [{"cell": (int(r), int(c))} for r, c in self.worlds[w].positions]

    def _batch(self) -> np.ndarray:
        return np.concatenate(
            [mf(world, obs) for world, mf, obs in zip(self.worlds, self._mf, self._obs)]
        )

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
        n = self.n_robots
        shape = self.observation_space.shape
        assert shape is not None
        obs_out = np.empty((self.num_envs, *shape), dtype=np.float32)
        rewards = np.zeros(self.num_envs, dtype=np.float32)
        dones = np.zeros(self.num_envs, dtype=bool)
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for w, world in enumerate(self.worlds):
            team = self._actions[w * n : (w + 1) * n]
            self._obs[w], rewards[w * n : (w + 1) * n], done = world.step_team(team)
            self._mf[w].record(team)
            block = self._mf[w](world, self._obs[w])
            for i, info in enumerate(self._cell_infos(w)):
                info["TimeLimit.truncated"] = False  # termination
                infos[w * n + i] = info
            if done:
                team_return = float(world.returns.sum())
                for i in range(n):
                    infos[w * n + i]["terminal_observation"] = block[i]
                    infos[w * n + i]["team_return"] = team_return
                dones[w * n : (w + 1) * n] = True
                self._reset_world(w, None)
                block = self._mf[w](world, self._obs[w])
            obs_out[w * n : (w + 1) * n] = block
        self._actions = None
        return obs_out, rewards, dones, infos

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
