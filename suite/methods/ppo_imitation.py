"""PPO warm-started by imitation of the rollout planner (``ppo_imitation``): its policy and critic
first clone the expert's team episodes, then train by PPO as ``ppo`` does."""

from __future__ import annotations

from typing import Any

from suite.looks import Family
from suite.methods.base import register
from suite.methods.imitation import Imitation, warm_start
from suite.methods.ppo import PPOLearner
from suite.vecenv import MeanFieldVecEnv


@register
class PPOImitation(PPOLearner):
    """PPO whose policy and critic first clone an expert's team episodes (``imitation``: see
    ``suite.methods.imitation.Imitation``), then train by PPO as ``ppo`` does. The
    demonstrations are extra work beyond the RL budget; ``config.json`` records it."""

    name = "ppo_imitation"
    display = "PPO+imitation"
    style = Family("#7F2D00", "#F2B45C", "d")  # PPO's family, darker and paler
    beyond_paper = True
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
        return {"imitation": warm_start(model.policy, venv, imitation, model.gamma, seed)}
