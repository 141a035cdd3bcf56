"""POMO-residual: a self-critical policy gradient over the 8 symmetric images of each start.

POMO (Kwon et al., NeurIPS 2020) trains a routing policy on several rollouts of the same instance
and takes their mean return as the baseline of each: no critic, and an advantage that measures a
trajectory against what the same policy earns on the same instance. Our instances have a natural
set of equivalent rollouts: the 8 symmetries of the square grid (``suite.methods.symmetry``) map a
start to 8 starts of the same objective, on which a network that is not equivariant acts
differently. So the training VecEnv (``SymmetricStartsVecEnv``) starts its worlds in groups of 8,
the 8 images of one random start; every rollout is one whole episode of every world, and the
advantage of robot i's step t in world w is the team's return from t on in w minus the mean of
the same over w's group (the episode's objective is the team's, so every robot of a world shares
its advantage). The update is PPO's clipped surrogate over those advantages (the critic is not
used: ``vf_coef`` 0).

The policy is PPO-residual's (``GreedyResidualPolicy``): its logits start as a scale times the
one-step gains after SSPG's earlier moves (``team_gains``), so training starts at deterministic
SSPG and learns corrections. At decision time the study may decode the 8 images too and keep the
best plan (``decoding = "symmetric"``); it then gives SSPG the same best of 8 in the same table.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
from stable_baselines3 import PPO

from suite.env import EnvConfig
from suite.env.batch import VectorisedWorlds
from suite.looks import Family
from suite.meanfield import MeanFieldConfig
from suite.methods.base import register
from suite.methods.ppo_residual import PPOResidual
from suite.methods.symmetry import N_SYMMETRIES, check_square, image_starts
from suite.vecenv import MeanFieldVecEnv

#: whose rewards a robot's move is credited with: the team's from the move on (``robot``: its
#: own and the later robots' of the timestep, then every later timestep's) or the whole
#: timestep's on (``timestep``)
CREDITS = ("robot", "timestep")


class SymmetricStartsVecEnv(MeanFieldVecEnv):
    """``MeanFieldVecEnv`` whose worlds start in groups of 8: world ``8k + g`` starts at symmetry
    g of the start world ``8k`` draws (every world still draws from its own generator, so the
    seeding is ``MeanFieldVecEnv``'s). Needs a square, dense grid (a vectorised batch)."""

    def __init__(
        self, config: EnvConfig, n_worlds: int, meanfield: MeanFieldConfig | None = None
    ) -> None:
        check_square(config, "pomo_residual")
        if n_worlds % N_SYMMETRIES:
            raise ValueError(
                f"n_worlds must be a multiple of {N_SYMMETRIES} (groups of the 8 symmetric "
                f"starts), got {n_worlds}"
            )
        super().__init__(config, n_worlds=n_worlds, meanfield=meanfield, vectorised=True)

    def _start_worlds(self, seeds: list[int | None]) -> np.ndarray:
        assert isinstance(self.batch, VectorisedWorlds)  # made vectorised in __init__
        drawn = self.batch.draw_starts(seeds)
        side = self.config.width
        starts = []
        for leader in drawn[::N_SYMMETRIES]:
            cells = [divmod(int(c), side) for c in leader]
            for g in range(N_SYMMETRIES):
                starts.append([r * side + c for r, c in image_starts(cells, g, False, side)])
        return self.batch.reset_to(np.array(starts))


class SymmetricPPO(PPO):
    """PPO whose advantages are POMO's shared baseline over each group of 8 symmetric worlds
    (the team's return from a move on minus the group's mean), one whole episode per rollout
    (``n_steps`` is the episode's length); see the module.

    :param credit: ``"robot"`` (the default: a move is credited with the rewards from it on) or
        ``"timestep"`` (with every reward of its timestep on).
    :param minibatches: gradient steps per epoch: the rollout (``n_steps`` × the VecEnv's
        sub-envs robot-steps) in this many parts (SB3's ``batch_size``, set from it).
    """

    def __init__(
        self, *args: Any, credit: str = "robot", minibatches: int = 8, **kwargs: Any
    ) -> None:
        if credit not in CREDITS:
            raise ValueError(f"credit must be one of {list(CREDITS)}, got {credit!r}")
        if isinstance(minibatches, bool) or not isinstance(minibatches, int) or minibatches < 1:
            raise ValueError(f"minibatches must be an integer ≥ 1, got {minibatches!r}")
        env = kwargs.get("env", args[1] if len(args) > 1 else None)
        if env is not None and "n_steps" in kwargs:  # None: SB3's load, which restores it
            kwargs["batch_size"] = -(-kwargs["n_steps"] * env.num_envs // minibatches)
        self.credit = credit
        super().__init__(*args, **kwargs)

    def collect_rollouts(self, env: Any, callback: Any, rollout_buffer: Any, n_rollout_steps: int):
        if not super().collect_rollouts(env, callback, rollout_buffer, n_rollout_steps):
            return False
        inner = env.venv if hasattr(env, "venv") else env
        e, n, t = inner.n_worlds, inner.n_robots, n_rollout_steps
        rewards = rollout_buffer.rewards.reshape(t, e, n).astype(np.float64)
        # the team's return from robot i's move at timestep t on: its own and the later robots'
        # rewards of the timestep (they decide after it), then every later timestep's
        later = np.flip(np.cumsum(np.flip(rewards.sum(axis=2), 0), 0), 0)  # (T, E): from t on
        later = np.concatenate([later[1:], np.zeros((1, e))])  # from t + 1 on
        within = np.flip(np.cumsum(np.flip(rewards, 2), 2), 2)  # (T, E, n): robots i.. at t
        if self.credit == "timestep":  # every robot of the timestep: the team's return from t on
            within = np.repeat(within[:, :, :1], n, axis=2)
        to_go = within + later[:, :, None]
        grouped = to_go.reshape(t, e // N_SYMMETRIES, N_SYMMETRIES, n)
        advantage = (grouped - grouped.mean(axis=2, keepdims=True)).reshape(t, e * n)
        rollout_buffer.advantages = advantage.astype(np.float32)
        rollout_buffer.returns = (advantage + rollout_buffer.values).astype(np.float32)
        return True


@register
class POMOResidual(PPOResidual):
    """PPO-residual's policy trained by ``SymmetricPPO`` in ``SymmetricStartsVecEnv``: 16 worlds
    (2 starts × 8 images) per rollout of one episode. ``n_steps`` is set to the episode's length;
    ``gamma`` and ``gae_lambda`` are unused (the advantage is the undiscounted team return to go,
    as the objective is)."""

    name = "pomo_residual"
    display = "POMO-residual"
    style = Family("#3B1E6E", "#9F86D6", "h")  # purple, dark and light
    beyond_paper = True
    summary = (
        "PPO-residual's policy trained POMO-style: the advantage is the team return minus the "
        "mean over the 8 symmetric images of the same start (no critic); obs_mode team_gains"
    )
    algorithm = SymmetricPPO
    obs_modes = ("team_gains",)
    n_worlds = 2 * N_SYMMETRIES
    hyperparameters = {
        **{
            k: v
            for k, v in PPOResidual.hyperparameters.items()
            if k not in ("n_steps", "batch_size")
        },
        "learning_rate": 3e-4,
        "minibatches": 8,  # gradient steps per epoch: the rollout (one episode) in 8 parts
        "n_epochs": 4,
        "ent_coef": 0.0,  # POMO's: the 8 images explore
        "normalize_advantage": True,
        "credit": "robot",
        "vf_coef": 0.0,
        "gain_scale": 30.0,
    }

    @classmethod
    def _make_venv(
        cls, config: EnvConfig, n_worlds: int, meanfield: MeanFieldConfig
    ) -> MeanFieldVecEnv:
        return SymmetricStartsVecEnv(config, n_worlds, meanfield)

    @classmethod
    def _algorithm_kwargs(cls, config: EnvConfig, params: dict[str, Any]) -> dict[str, Any]:
        params = copy.deepcopy(super()._algorithm_kwargs(config, params))
        params["n_steps"] = config.budget_moves  # one rollout: one whole episode of every world
        return params
