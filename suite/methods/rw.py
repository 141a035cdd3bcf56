"""Random waypoint (the paper's RW baseline): each robot moves to a uniformly random on-grid neighbour.

The robots neither communicate nor read the Gaussian process.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from suite.env import EnvConfig, InfoSamplingEnv
from suite.env.rules import move_targets
from suite.looks import Style
from suite.methods.base import WORLDS_TOGETHER, Method, register


@register
class RandomWaypoint(Method):
    name = "rw"
    display = "RW"
    style = Style("#8C8C8C", "X", (0, (1, 1.5)))
    summary = "random waypoint: a uniformly random on-grid neighbour per robot per step"

    def act(self, env: InfoSamplingEnv, observations: dict[str, np.ndarray]) -> dict[str, int]:
        actions = {}
        for i, agent in enumerate(env.agents):
            allowed = np.flatnonzero(env.on_grid(i))
            actions[agent] = int(self.rng.choice(allowed))
        return actions

    def episodes_together(self, config: EnvConfig) -> int:
        return WORLDS_TOGETHER

    def act_worlds(self, worlds: Any, rngs: Sequence[np.random.Generator]) -> np.ndarray:
        _, ok = move_targets(worlds.config, worlds.positions)  # (E, n, 8)
        counts = ok.sum(axis=2)
        # one rng.integers(0, counts) per world draws as act's rng.choice, robot by robot
        picks = np.stack([rng.integers(0, counts[w]) for w, rng in enumerate(rngs)])
        return np.argmax(np.cumsum(ok, axis=2) > picks[..., None], axis=2)
