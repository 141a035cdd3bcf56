"""RecurrentPPO (sb3-contrib, MlpLstmPolicy), parameter-shared over the mean-field VecEnv.

The policy is sb3-contrib's ``RecurrentActorCriticPolicy`` with one change of speed, not of
arithmetic: ``_process_sequence`` runs the LSTM over a whole padded sequence in one call whenever
episodes start only at a sequence's first step, which is how ``RecurrentRolloutBuffer`` cuts its
training sequences. sb3-contrib loops over the steps one by one as soon as any episode starts in a
sequence; our episodes are short (about 20 steps), so every training sequence has one and the loop
ran always. Resetting the first step's state and running the whole sequence computes the same
function (``tests/test_learners.py`` checks outputs and gradients against the loop).
"""

from __future__ import annotations

import torch as th
from sb3_contrib import RecurrentPPO
from sb3_contrib.common.recurrent.policies import RecurrentActorCriticPolicy
from torch import nn

from suite.looks import Family
from suite.methods.base import register
from suite.methods.masking import AdmissibleActorCritic
from suite.methods.sb3_common import SB3Learner


class SequenceLstmPolicy(AdmissibleActorCritic, RecurrentActorCriticPolicy):  # type: ignore[misc]
    """``MlpLstmPolicy`` whose LSTM runs each training sequence in one call (see the module),
    sampling among admissible moves only (``suite.methods.masking``)."""

    @staticmethod
    def _process_sequence(
        features: th.Tensor,
        lstm_states: tuple[th.Tensor, th.Tensor],
        episode_starts: th.Tensor,
        lstm: nn.LSTM,
    ) -> tuple[th.Tensor, th.Tensor]:  # (as sb3-contrib annotates it: output, (h, c))
        n_seq = lstm_states[0].shape[1]
        starts = episode_starts.reshape((n_seq, -1)).swapaxes(0, 1)
        if starts.shape[0] == 1 or bool(th.any(starts[1:] != 0.0)):
            # one step (collection), or an episode starts inside a sequence: sb3-contrib's loop
            return RecurrentActorCriticPolicy._process_sequence(
                features, lstm_states, episode_starts, lstm
            )
        # episodes start at most at step 0: the loop's reset there, then the sequence in one call
        keep = (1.0 - starts[0]).view(1, n_seq, 1)
        sequence = features.reshape((n_seq, -1, lstm.input_size)).swapaxes(0, 1)
        output, states = lstm(sequence, (keep * lstm_states[0], keep * lstm_states[1]))
        return th.flatten(output.transpose(0, 1), start_dim=0, end_dim=1), states  # type: ignore[return-value]


@register
class RecurrentPPOLearner(SB3Learner):
    name = "recurrent_ppo"
    display = "RecurrentPPO"
    style = Family("#5F4B00", "#C9B800", "P")  # olive: dark yellow and yellow
    summary = "RecurrentPPO (sb3-contrib), one LSTM policy shared by all robots, mean action in the observation"
    algorithm = RecurrentPPO
    policy = SequenceLstmPolicy
    hyperparameters = {
        "learning_rate": 1e-3,
        "n_steps": 64,
        "batch_size": 256,
        "n_epochs": 5,
        "gamma": 0.99,
        "gae_lambda": 0.95,
        "ent_coef": 0.01,
        "policy_kwargs": {"lstm_hidden_size": 64, "net_arch": [64]},
    }
