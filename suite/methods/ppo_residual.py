"""PPO whose policy starts as greedy on the moves' one-step gains and learns corrections to it
(``ppo_residual``), sampling among admissible moves only (``suite.methods.masking``)."""

from __future__ import annotations

import copy
from typing import Any, ClassVar

import torch as th
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import MlpExtractor
from torch import nn

from suite.env import EnvConfig
from suite.env.config import MOVES
from suite.env.rules import observation_dim
from suite.looks import Family
from suite.methods.base import register
from suite.methods.masking import AdmissibleActorCritic
from suite.methods.ppo import PPOLearner


class GainsLatent(nn.Module):
    """SB3's ``MlpExtractor`` whose actor latent also carries the 8 one-step gains of the
    observation (columns ``gain_start`` to ``gain_start + 8``), so the action head sees them
    directly: a linear head over them can be greedy on the gains."""

    def __init__(
        self,
        feature_dim: int,
        net_arch: Any,
        activation_fn: type[nn.Module],
        device: Any,
        gain_start: int,
    ) -> None:
        super().__init__()
        self.mlp = MlpExtractor(feature_dim, net_arch, activation_fn, device)
        self.gain_start = gain_start
        self.latent_dim_pi = self.mlp.latent_dim_pi + len(MOVES)
        self.latent_dim_vf = self.mlp.latent_dim_vf

    def forward(self, features: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        return self.forward_actor(features), self.forward_critic(features)

    def forward_actor(self, features: th.Tensor) -> th.Tensor:
        gains = features[:, self.gain_start : self.gain_start + len(MOVES)]
        return th.cat([self.mlp.forward_actor(features), gains], dim=1)

    def forward_critic(self, features: th.Tensor) -> th.Tensor:
        return self.mlp.forward_critic(features)


class GreedyResidualPolicy(AdmissibleActorCritic, ActorCriticPolicy):  # type: ignore[misc]
    """An actor-critic policy whose logits are ``gain_scale`` × each move's one-step gain plus a
    correction from the MLP (the head's weights on the gains start at ``gain_scale`` · I, on the
    MLP's latent at SB3's small orthogonal init, and all of them train).

    Untrained, its most likely move is the move of largest feature: with ``obs_mode="team_gains"``
    that is deterministic SSPG's move (the features are the gains after SSPG's moves for the robots
    before it, in an order-keeping squash), with ``"gains"`` greedy with each robot unaware of its
    teammates' moves in the same timestep. PPO then learns where that is wrong, from the patches,
    the budget left and the mean action.
    """

    def __init__(self, *args: Any, gain_start: int, gain_scale: float = 100.0, **kwargs: Any):
        self.gain_start, self.gain_scale = int(gain_start), float(gain_scale)
        super().__init__(*args, **kwargs)

    def _build_mlp_extractor(self) -> None:
        self.mlp_extractor = GainsLatent(  # type: ignore[assignment]
            self.features_dim, self.net_arch, self.activation_fn, self.device, self.gain_start
        )

    def _build(self, lr_schedule: Any) -> None:
        super()._build(lr_schedule)
        with th.no_grad():  # after SB3's init; the optimizer holds these same tensors
            head: th.Tensor = self.action_net.weight  # type: ignore[assignment]  # (8, latent + 8)
            head[:, -len(MOVES) :] = self.gain_scale * th.eye(len(MOVES))

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return {
            **super()._get_constructor_parameters(),
            "gain_start": self.gain_start,
            "gain_scale": self.gain_scale,
        }


@register
class PPOResidual(PPOLearner):
    """PPO with ``GreedyResidualPolicy``: it starts as greedy on the one-step gains of its input
    (``team_gains``: deterministic SSPG; ``gains``: greedy blind to teammates' same-timestep
    moves) and learns corrections; it trains on those two inputs only. ``gain_scale`` sets how
    sharply the untrained policy prefers the move of largest feature (features lie in [0, 1])."""

    name = "ppo_residual"
    display = "PPO-residual"
    style = Family("#4A1A00", "#FFD08A", "p")  # PPO's family, darkest and palest
    beyond_paper = True
    summary = (
        "PPO whose logits start as a scale times the moves' one-step gains (team_gains: "
        "deterministic SSPG) and learn corrections; obs_mode team_gains or gains"
    )
    policy = GreedyResidualPolicy  # type: ignore[assignment]
    obs_modes: ClassVar[tuple[str, ...] | None] = ("team_gains", "gains")
    hyperparameters = {**PPOLearner.hyperparameters, "gain_scale": 100.0}
    own_options: ClassVar[tuple[str, ...]] = ("gain_scale",)

    @classmethod
    def resolve_hyperparameters(cls, hyperparameters: dict[str, Any] | None) -> dict[str, Any]:
        params = super().resolve_hyperparameters(hyperparameters)
        scale = params["gain_scale"]
        if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not scale > 0:
            raise ValueError(f"gain_scale must be a number > 0, got {scale!r}")
        return params

    @classmethod
    def _algorithm_kwargs(cls, config: EnvConfig, params: dict[str, Any]) -> dict[str, Any]:
        params = copy.deepcopy(params)
        params["policy_kwargs"] = {
            **params.get("policy_kwargs", {}),
            # the gains are the last 8 columns of the world's observation (the mean action and
            # the admissible moves follow)
            "gain_start": observation_dim(config) - len(MOVES),
            "gain_scale": float(params.pop("gain_scale")),
        }
        return params
