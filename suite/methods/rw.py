"""Random waypoint (the paper's RW baseline): each robot moves to a uniformly random on-grid neighbour.

The robots neither communicate nor read the Gaussian process.
"""

from __future__ import annotations

import numpy as np

from suite.env import InfoSamplingEnv
from suite.looks import Style
from suite.methods.base import Method, register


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
