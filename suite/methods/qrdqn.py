"""QR-DQN (sb3-contrib), parameter-shared over the mean-field VecEnv, acting and bootstrapping
among admissible moves (``suite.methods.masking``)."""

from __future__ import annotations

from suite.looks import Family
from suite.methods.base import register
from suite.methods.masking import MaskedQRDQN, MaskedQRDQNPolicy
from suite.methods.sb3_common import SB3Learner


@register
class QRDQNLearner(SB3Learner):
    name = "qrdqn"
    display = "QR-DQN"
    style = Family("#A8447F", "#E3A6C8", "v")  # reddish purple, dark and light
    summary = "QR-DQN (sb3-contrib), one quantile network shared by all robots, mean action in the observation"
    algorithm = MaskedQRDQN
    policy = MaskedQRDQNPolicy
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
        "policy_kwargs": {"net_arch": [64, 64], "n_quantiles": 25},
    }
