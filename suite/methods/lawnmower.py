"""Lawnmower: the coverage baseline. The grid is split into one strip of columns per robot (rows
when the grid is taller than wide) and each robot sweeps its strip boustrophedon-style.

A robot first walks (diagonally where it can) to the cell of its sweep nearest to its start, then
follows the sweep from there; the sweep turns at the strip's edges and wraps around at the end. It
reads no Gaussian process.
"""

from __future__ import annotations

import numpy as np

from suite.env import MOVES, EnvConfig, InfoSamplingEnv
from suite.looks import Style
from suite.methods.base import Method, register

_MOVE_INDEX = {move: i for i, move in enumerate(MOVES)}


def sweep_order(config: EnvConfig, robot: int) -> list[tuple[int, int]]:
    """The boustrophedon sweep of ``robot``'s strip, as a list of (row, col) cells."""
    transpose = config.height > config.width
    height, width = (config.width, config.height) if transpose else (config.height, config.width)
    n = config.n_robots
    bounds = np.linspace(0, width, n + 1).round().astype(int)
    lo, hi = int(bounds[robot]), max(int(bounds[robot + 1]), int(bounds[robot]) + 1)
    hi = min(hi, width)
    lo = min(lo, width - 1)
    cells = []
    for r in range(height):
        cols = range(lo, hi) if r % 2 == 0 else range(hi - 1, lo - 1, -1)
        cells += [(r, c) for c in cols]
    return [(c, r) for r, c in cells] if transpose else cells


def _step_towards(src: tuple[int, int], dst: tuple[int, int]) -> int:
    move = (int(np.sign(dst[0] - src[0])), int(np.sign(dst[1] - src[1])))
    return _MOVE_INDEX.get(move, 0)


@register
class Lawnmower(Method):
    name = "lawnmower"
    display = "Lawnmower"
    style = Style("#CC79A7", "*", (0, (5, 1.5, 1, 1.5, 1, 1.5)))
    summary = "lawnmower: one strip per robot, swept boustrophedon-style"

    def reset(self, env: InfoSamplingEnv, rng: np.random.Generator) -> None:
        super().reset(env, rng)
        self._sweeps = [sweep_order(env.config, i) for i in range(env.n_robots)]
        self._next = []  # index of the sweep cell each robot heads for: the nearest one first
        for i, sweep in enumerate(self._sweeps):
            r, c = env.positions[i]
            dist = [max(abs(r - sr), abs(c - sc)) for sr, sc in sweep]
            self._next.append(int(np.argmin(dist)))

    def act(self, env: InfoSamplingEnv, observations: dict[str, np.ndarray]) -> dict[str, int]:
        actions = {}
        for i, agent in enumerate(env.agents):
            here = (int(env.positions[i, 0]), int(env.positions[i, 1]))
            sweep = self._sweeps[i]
            while sweep[self._next[i] % len(sweep)] == here:
                self._next[i] += 1
                if len(sweep) == 1:
                    break
            target = sweep[self._next[i] % len(sweep)]
            actions[agent] = _step_towards(here, target) if target != here else 0
        return actions
