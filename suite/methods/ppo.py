"""PPO (Stable-Baselines3), parameter-shared over the mean-field VecEnv."""

from __future__ import annotations

from stable_baselines3 import PPO

from suite.methods.base import register
from suite.methods.sb3_common import SB3Learner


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
