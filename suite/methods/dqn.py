"""DQN (Stable-Baselines3), parameter-shared over the mean-field VecEnv, acting and bootstrapping
among admissible moves (``suite.methods.masking``)."""

from __future__ import annotations

from suite.looks import Family
from suite.methods.base import register
from suite.methods.masking import MaskedDQN, MaskedDQNPolicy
from suite.methods.sb3_common import SB3Learner


@register
class DQNLearner(SB3Learner):
    name = "dqn"
    display = "DQN"
    style = Family("#00745A", "#4CC3A2", "^")  # bluish green, dark and light
    summary = "DQN (SB3), one Q-network shared by all robots, mean action in the observation"
    algorithm = MaskedDQN
    policy = MaskedDQNPolicy
    hyperparameters = {
        "learning_rate": 1e-3,
        "buffer_size": 50_000,
        "learning_starts": 500,
        "batch_size": 128,
        "gamma": 0.99,
        "train_freq": 1,
        "gradient_steps": 1,
        "target_update_interval": 500,
        "exploration_fraction": 0.5,
        "exploration_final_eps": 0.05,
        "policy_kwargs": {"net_arch": [64, 64]},
    }
