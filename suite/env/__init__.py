"""The world: EnvConfig and the PettingZoo environment (no learning code)."""

from suite.env.batch import WorldBatch, world_batch  # noqa: I001  (after env: it builds on it)
from suite.env.config import ACTION_NAMES, MOVES, START_MODES, EnvConfig
from suite.env.inputs import INPUTS, ObsMode, obs_mode, obs_modes, register_input
from suite.env.env import InfoSamplingEnv, StepPlanner, prior_of

__all__ = [
    "ACTION_NAMES",
    "MOVES",
    "INPUTS",
    "ObsMode",
    "START_MODES",
    "EnvConfig",
    "InfoSamplingEnv",
    "StepPlanner",
    "WorldBatch",
    "world_batch",
    "obs_mode",
    "obs_modes",
    "prior_of",
    "register_input",
]
