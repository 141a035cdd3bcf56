"""PPO (Stable-Baselines3), parameter-shared over the mean-field VecEnv, sampling among admissible
moves only (``suite.methods.masking``). Its variants live apart, so that a ``ppo`` cell depends on
this module only: PPO warm-started by imitation of the rollout planner in
``suite.methods.ppo_imitation``, PPO whose policy starts as greedy on the moves' one-step gains in
``suite.methods.ppo_residual``."""

from __future__ import annotations

from stable_baselines3 import PPO

from suite.looks import Family
from suite.methods.base import register
from suite.methods.masking import MaskedActorCriticPolicy
from suite.methods.sb3_common import SB3Learner


@register
class PPOLearner(SB3Learner):
    name = "ppo"
    display = "PPO"
    style = Family("#D55E00", "#E69F00", "s")  # vermillion, orange
    summary = "PPO (SB3), one MLP policy shared by all robots, mean action in the observation"
    algorithm = PPO
    policy = MaskedActorCriticPolicy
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
