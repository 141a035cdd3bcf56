"""Admissible moves for every learner: the paper's action set A(v), the king moves that stay on
the grid.

A learner's observation ends with the robot's admissible moves, 8 entries of 1 (on the grid) or 0
(``suite.meanfield``: world observation, mean action, admissible moves). Every learner reads the
mask from there, so acting and learning targets see the same set, the replay buffers and rollout
buffers need nothing new, and a policy moved to another grid or team masks by that world:

- DQN and QR-DQN: the Q-values (quantiles) of inadmissible moves are ``FILL``, so the greedy
  action and the target's max are over admissible moves only; ε-exploration and the warm-up's
  random actions draw among admissible moves (``AdmissibleExploration``).
- PPO, RecurrentPPO, PPO-residual and PPO+imitation: the logits of inadmissible moves are
  ``FILL`` (sb3-contrib's ``MaskableCategorical`` uses the same value), in acting, in the
  log-probabilities and entropies of the update and in behaviour cloning
  (``AdmissibleActorCritic``).
- MF-LSTM-DQN masks its Q-values the same way (``suite.methods.mf_lstm_dqn.policies``).

A robot with no admissible move (none exists on a grid of two or more cells) would have every
move allowed, so that a max is never over an empty set.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from sb3_contrib import QRDQN
from sb3_contrib.qrdqn.policies import QRDQNPolicy, QuantileNetwork
from stable_baselines3 import DQN
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.dqn.policies import DQNPolicy, QNetwork

from suite.env.config import MOVES

N_MOVES = len(MOVES)
#: the value of an inadmissible move's Q-value or logit (finite, so that 0 · FILL = 0 in a
#: Boltzmann target and an entropy)
FILL = -1e8


def admissible(obs: th.Tensor) -> th.Tensor:
    """The admissible moves (…, 8) bool of learner observations (…, d): their last 8 entries."""
    mask = obs[..., -N_MOVES:] > 0.5
    return mask | ~mask.any(dim=-1, keepdim=True)


def admissible_np(obs: np.ndarray) -> np.ndarray:
    """``admissible`` of a numpy batch of observations (B, d) or one observation (d,)."""
    mask = np.asarray(obs)[..., -N_MOVES:] > 0.5
    return mask | ~mask.any(axis=-1, keepdims=True)


def masked(values: th.Tensor, mask: th.Tensor) -> th.Tensor:
    """``values`` (…, 8) with the inadmissible moves' entries set to ``FILL``."""
    return th.where(mask, values, th.full_like(values, FILL))


def uniform_admissible(rng: np.random.Generator, obs: np.ndarray) -> np.ndarray:
    """One uniformly random admissible move per observation (…, d), drawn by ``rng`` (a
    learner's own generator; ``random_admissible`` draws with an action space's)."""
    draws = np.where(admissible_np(obs), rng.random((*obs.shape[:-1], N_MOVES)), -1.0)
    return draws.argmax(axis=-1)


def random_admissible(space: spaces.Discrete, obs: np.ndarray) -> np.ndarray:
    """One uniformly random admissible move per observation row, drawn by ``space``'s own
    generator (the one SB3 seeds), as ``space.sample()`` draws an unmasked one."""
    masks = admissible_np(obs).reshape(-1, N_MOVES).astype(np.int8)
    return np.array([space.sample(mask=m) for m in masks])


# ------------------------------------------------------------------------- value learners
class MaskedQNetwork(QNetwork):
    """SB3's ``QNetwork`` with inadmissible moves' Q-values at ``FILL``."""

    def forward(self, obs: th.Tensor) -> th.Tensor:  # type: ignore[override]
        return masked(super().forward(obs), admissible(obs))


class MaskedDQNPolicy(DQNPolicy):
    """DQN's ``MlpPolicy`` over ``MaskedQNetwork`` (online and target network alike)."""

    def make_q_net(self) -> QNetwork:
        net_args = self._update_features_extractor(self.net_args, features_extractor=None)
        return MaskedQNetwork(**net_args).to(self.device)


class MaskedQuantileNetwork(QuantileNetwork):
    """sb3-contrib's ``QuantileNetwork`` with inadmissible moves' quantiles at ``FILL``."""

    def forward(self, obs: th.Tensor) -> th.Tensor:  # type: ignore[override]
        return masked(super().forward(obs), admissible(obs)[:, None, :])


class MaskedQRDQNPolicy(QRDQNPolicy):
    """QR-DQN's ``MlpPolicy`` over ``MaskedQuantileNetwork``."""

    def make_quantile_net(self) -> QuantileNetwork:
        net_args = self._update_features_extractor(self.net_args, features_extractor=None)
        return MaskedQuantileNetwork(**net_args).to(self.device)


class AdmissibleExploration:
    """DQN's ε-greedy ``predict`` and warm-up ``_sample_action`` (SB3's, one coin per batch as
    SB3 tosses it), drawing their random actions among admissible moves."""

    action_space: spaces.Discrete
    exploration_rate: float
    num_timesteps: int
    policy: Any
    _last_obs: Any

    def predict(
        self,
        observation: np.ndarray,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        if not deterministic and np.random.rand() < self.exploration_rate:
            action = random_admissible(self.action_space, observation)
            if np.ndim(observation) == 1:
                action = action.reshape(())
            return action, state
        return self.policy.predict(observation, state, episode_start, deterministic)

    def _sample_action(
        self, learning_starts: int, action_noise: Any = None, n_envs: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        if self.num_timesteps < learning_starts:
            action = random_admissible(self.action_space, self._last_obs)
        else:
            action, _ = self.predict(self._last_obs, deterministic=False)
        return action, action


class MaskedDQN(AdmissibleExploration, DQN):  # type: ignore[misc]
    """SB3's DQN acting and bootstrapping among admissible moves only."""


class MaskedQRDQN(AdmissibleExploration, QRDQN):  # type: ignore[misc]
    """sb3-contrib's QR-DQN acting and bootstrapping among admissible moves only."""


# -------------------------------------------------------------------------- actor-critics
class AdmissibleActorCritic:
    """Mix into an SB3 actor-critic policy (before it): the categorical distribution of every
    entry point that reads observations (``forward``, ``evaluate_actions``,
    ``get_distribution``, and ``predict`` through it) has the inadmissible moves' logits at
    ``FILL``. The LSTM policies' signatures pass through unchanged."""

    _admissible: th.Tensor | None = None

    @contextmanager
    def _masking(self, obs: Any) -> Iterator[None]:
        self._admissible = admissible(obs)
        try:
            yield
        finally:
            self._admissible = None

    def forward(self, obs: th.Tensor, *args: Any, **kwargs: Any) -> Any:
        with self._masking(obs):
            return super().forward(obs, *args, **kwargs)  # type: ignore[misc]

    def evaluate_actions(self, obs: th.Tensor, *args: Any, **kwargs: Any) -> Any:
        with self._masking(obs):
            return super().evaluate_actions(obs, *args, **kwargs)  # type: ignore[misc]

    def get_distribution(self, obs: th.Tensor, *args: Any, **kwargs: Any) -> Any:
        with self._masking(obs):
            return super().get_distribution(obs, *args, **kwargs)  # type: ignore[misc]

    def _get_action_dist_from_latent(self, latent_pi: th.Tensor, *args: Any) -> Any:
        mask = self._admissible
        if mask is None:
            raise RuntimeError(
                "an admissible-move policy builds its distribution from observations only "
                "(forward, evaluate_actions, get_distribution)"
            )
        logits = masked(self.action_net(latent_pi), mask)  # type: ignore[attr-defined]
        return self.action_dist.proba_distribution(action_logits=logits)  # type: ignore[attr-defined]


class MaskedActorCriticPolicy(AdmissibleActorCritic, ActorCriticPolicy):  # type: ignore[misc]
    """PPO's ``MlpPolicy`` sampling among admissible moves only."""
