"""PPO (Stable-Baselines3), parameter-shared over the mean-field VecEnv; and PPO warm-started by
imitation of the rollout planner (``ppo_imitation``)."""

from __future__ import annotations

import time
from typing import Any

from stable_baselines3 import PPO

from suite.methods.base import register
from suite.methods.imitation import Imitation, behaviour_clone, demonstrations
from suite.methods.sb3_common import SB3Learner
from suite.vecenv import MeanFieldVecEnv


@register
class PPOLearner(SB3Learner):
    name = "ppo"
    summary = "PPO (SB3), one MLP policy shared by all robots, mean action in the observation"
    algorithm = PPO
    hyperparameters = {
        "learning_rate": 1e-3,
        "n_steps": 128,  # per sub-env; a rollout is n_steps × n_worlds × n_robots robot-steps
        "batch_size": 256,
        "n_epochs": 5,
        "gamma": 0.99,
        "gae_lambda": 0.95,
        "ent_coef": 0.01,
        "policy_kwargs": {"net_arch": [64, 64]},
    }


@register
class PPOImitation(PPOLearner):
    """PPO whose policy and critic first clone an expert's team episodes (``imitation``: see
    ``suite.methods.imitation.Imitation``), then train by PPO as ``ppo`` does. The
    demonstrations are extra work beyond the RL budget; ``config.json`` records it."""

    name = "ppo_imitation"
    summary = (
        "PPO warm-started by behaviour cloning of the rollout planner (policy and critic), then "
        "trained as ppo"
    )
    hyperparameters = {
        **PPOLearner.hyperparameters,
        "imitation": {"expert": "rollout", "episodes": 64, "epochs": 50},
    }
    own_options = ("imitation",)

    @classmethod
    def resolve_hyperparameters(cls, hyperparameters: dict[str, Any] | None) -> dict[str, Any]:
        params = super().resolve_hyperparameters(hyperparameters)
        Imitation.of(params["imitation"])  # a bad option fails here, before any work
        return params

    @classmethod
    def _warm_start(
        cls, model: Any, venv: MeanFieldVecEnv, options: dict[str, Any], seed: int
    ) -> dict[str, Any]:
        imitation = Imitation.of(options.get("imitation", {}))
        start = time.perf_counter()
        demos = demonstrations(venv, imitation.expert, imitation.episodes, model.gamma)
        collected = time.perf_counter() - start
        stats = behaviour_clone(model.policy, demos, imitation, seed)
        return {
            "imitation": {
                "expert": imitation.expert,
                "episodes": int(len(demos["team_returns"])),
                "robot_steps": int(len(demos["actions"])),
                "expert_team_return_mean": float(demos["team_returns"].mean()),
                "demonstration_seconds": collected,
                "cloning_seconds": time.perf_counter() - start - collected,
                **stats,
            }
        }
