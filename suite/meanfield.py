"""The mean action (the paper's Eq. 6) and the observation it completes; numpy only.

Robot i's mean action is the average of the one-hot actions of its neighbours N_i at the
previous timestep (zeros at the first, or when N_i is empty):

    ā_i = (1 / |N_i|) Σ_{j ∈ N_i} onehot(a_j),

N_i = every other robot (default), every robot including i (``include_self``, as in Yang et al.'s
reference code), or only those within Euclidean distance ``radius`` cells of robot i at the time of
the observation. ``zeroed`` makes it zeros throughout (the observation keeps its width): the
ablation of the paper's mean field, for any learner. Every learner uses
``MeanFieldConfig.of_actions`` and ``MeanFieldObservation``: one definition.
The parameter-shared Stable-Baselines3 VecEnv built on them is ``suite.vecenv.MeanFieldVecEnv``.

A learner's observation of robot i is the world's observation, its mean action, then its
admissible moves (8 entries, 1 where the move stays on the grid: the paper's action set A(v)),
which every learner masks its actions and targets by (``suite.methods.masking``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces

from suite.env import MOVES, EnvConfig, InfoSamplingEnv
from suite.env.rules import move_targets, observation_dim

N_ACTIONS = len(MOVES)


@dataclass(frozen=True)
class MeanFieldConfig:
    """Which robots a robot's mean action averages over."""

    include_self: bool = False
    """Average the whole group, robot i included (Yang et al.'s code), instead of the others."""
    radius: float | None = None
    """Only robots within this Euclidean distance (cells); None = all robots."""
    zeroed: bool = False
    """The mean action is zeros at every step (the ablation of the mean field: the learner's
    input keeps its width and never carries its teammates' actions)."""

    def __post_init__(self) -> None:
        for name in ("include_self", "zeroed"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be True or False, got {getattr(self, name)!r}")
        if self.radius is not None and (
            isinstance(self.radius, bool)
            or not isinstance(self.radius, (int, float))
            or not np.isfinite(self.radius)
            or self.radius < 0
        ):
            raise ValueError(f"radius must be None or a finite number ≥ 0, got {self.radius!r}")

    def of_actions(self, actions: np.ndarray, positions: np.ndarray) -> np.ndarray:
        """(E, n, 8) mean actions of E teams' actions (E, n) at ``positions`` (E, n, 2), by this
        config (zeros when ``zeroed``)."""
        if self.zeroed:
            return np.zeros((*np.shape(actions), N_ACTIONS))
        return mean_action_batch(actions, positions, self.include_self, self.radius)

    def to_dict(self) -> dict[str, Any]:
        """What a saved model records (``from_dict`` reads it; ``zeroed`` may be absent)."""
        return {"include_self": self.include_self, "radius": self.radius, "zeroed": self.zeroed}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> MeanFieldConfig:
        unknown = set(data) - {"include_self", "radius", "zeroed"}
        if unknown:
            raise ValueError(
                f"meanfield: unknown options {sorted(unknown)}; allowed: "
                "['include_self', 'radius', 'zeroed']"
            )
        return cls(
            bool(data.get("include_self", False)), data.get("radius"), data.get("zeroed", False)
        )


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
    if radius is None:  # every other robot (and itself): counts of whole numbers, exact
        count = n if include_self else n - 1
        if count == 0:
            return np.zeros_like(onehot)
        total = onehot.sum(axis=1, keepdims=True)
        total = np.broadcast_to(total, onehot.shape) if include_self else total - onehot
        return total / count
    d2 = np.sum((positions[:, :, None, :] - positions[:, None, :, :]) ** 2, axis=-1)
    weights = (d2 <= radius**2).astype(np.float64)
    if not include_self:
        weights = weights * (1.0 - np.eye(n))[None]
    counts = weights.sum(axis=-1, keepdims=True)
    total = weights @ onehot
    return np.divide(total, counts, out=np.zeros_like(total), where=counts > 0)


class MeanFieldObservation:
    """Builds each robot's observation: the env's observation, its mean action and its admissible
    moves (``learner_observations``)."""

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
        """(n, obs_dim + 16) float32 batch, robots in index order, from the env's dict or
        array."""
        positions = np.asarray(env.positions)
        if self.previous is None:
            mf = np.zeros((len(positions), N_ACTIONS))
        else:
            mf = self.meanfield.of_actions(self.previous[None], positions[None])[0]
        if isinstance(observations, dict):
            observations = np.stack([observations[a] for a in env.possible_agents])
        return learner_observations(env.config, observations[None], mf[None], positions[None])[0]


def learner_observations(
    config: EnvConfig, world: np.ndarray, meanact: np.ndarray, positions: np.ndarray
) -> np.ndarray:
    """(E, n, obs_dim + 16) float32: E worlds' observations (E, n, obs_dim), then the robots'
    mean actions (E, n, 8), then their admissible moves at ``positions`` (E, n, 2)."""
    _, ok = move_targets(config, positions)
    return np.concatenate([world, meanact, ok], axis=-1, dtype=np.float32)


#: entries a learner's observation adds to the world's: the mean action and the admissible moves
LEARNER_EXTRA = 2 * N_ACTIONS


def observation_space(config: EnvConfig) -> spaces.Box:
    """The robot observation space of a config for a learner: the world's, then the mean action
    and the admissible moves."""
    return spaces.Box(0.0, 1.0, shape=(observation_dim(config) + LEARNER_EXTRA,), dtype=np.float32)
