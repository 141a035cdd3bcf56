"""Shared-state predictive greedy (the paper's SSPG baseline).

Robot by robot in index order, each robot takes the on-grid move with the largest immediate reward
given the shared state, which includes the moves of the robots before it in this timestep; ties
(within ``tie_tol``) are broken at random with the episode's generator, as the paper's baseline
does, or with ``tie_break="first"`` by the lowest action index: that deterministic SSPG is the base
policy of ``rollout``. With ``epsilon`` > 0 each robot takes a uniformly random admissible move
instead, with that probability (the episode's generator): SSPG explored as a learner explores, for
the protocol study's best-of-N selection.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from suite.env import EnvConfig, InfoSamplingEnv
from suite.looks import Style
from suite.methods.base import WORLDS_TOGETHER, Method, register

TIE_BREAKS = ("random", "first")


@register
class SharedStatePredictiveGreedy(Method):
    """:param tie_tol: gains within this of the best (absolute, in nats) count as ties.
    :param tie_break: ``"random"`` (the episode's generator) or ``"first"`` (the lowest action
        index: deterministic).
    :param epsilon: the probability that a robot's move is a uniformly random admissible one
        (0: SSPG itself).
    """

    name = "sspg"
    display = "SSPG"
    style = Style("#000000", "D", "-.")
    explores = True
    bench_env = "sspg"
    summary = "shared-state predictive greedy: best immediate reward, robots in index order"

    def __init__(
        self,
        config: EnvConfig,
        tie_tol: float = 1e-12,
        tie_break: str = "random",
        epsilon: float = 0.0,
    ) -> None:
        super().__init__(config)
        if not tie_tol >= 0:
            raise ValueError(f"tie_tol must be a number ≥ 0, got {tie_tol!r}")
        if tie_break not in TIE_BREAKS:
            raise ValueError(f"tie_break must be one of {TIE_BREAKS}, got {tie_break!r}")
        if (
            isinstance(epsilon, bool)
            or not isinstance(epsilon, (int, float))
            or not 0 <= epsilon <= 1
        ):
            raise ValueError(f"epsilon must be a number in [0, 1], got {epsilon!r}")
        self.tie_tol = float(tie_tol)
        self.tie_break = tie_break
        self.epsilon = float(epsilon)

    def act(self, env: InfoSamplingEnv, observations: dict[str, np.ndarray]) -> dict[str, int]:
        actions = {}
        with env.lookahead() as plan:
            for i, agent in enumerate(env.agents):
                gains = plan.gains(i)
                on_grid = plan.targets(i)[1]
                best = gains[on_grid].max()
                ties = np.flatnonzero(on_grid & (gains >= best - self.tie_tol))
                first = len(ties) == 1 or self.tie_break == "first"
                action = int(ties[0] if first else self.rng.choice(ties))
                if self.epsilon and self.rng.random() < self.epsilon:
                    action = int(self.rng.choice(np.flatnonzero(on_grid)))
                plan.place(i, action)
                actions[agent] = action
        return actions

    def episodes_together(self, config: EnvConfig) -> int:
        return WORLDS_TOGETHER

    def act_worlds(
        self,
        worlds: Any,
        rngs: Sequence[np.random.Generator],
        epsilons: Sequence[float] | None = None,
    ) -> np.ndarray:
        """``Method.act_worlds``; ``epsilons`` (one per world) replaces ``epsilon`` world by
        world (the protocol's best-of-N explores each episode with its own ε)."""
        eps = [self.epsilon] * len(rngs) if epsilons is None else list(epsilons)
        moves: list[np.ndarray] = []

        def choose(i: int, gains: np.ndarray, on_grid: np.ndarray) -> np.ndarray:
            # act's choice and draws, world by world, each after the earlier robots' moves
            best = np.where(on_grid, gains, -np.inf).max(axis=1)
            tied = on_grid & (gains >= best[:, None] - self.tie_tol)
            out = np.empty(len(rngs), dtype=np.intp)
            for w, rng in enumerate(rngs):
                ties = np.flatnonzero(tied[w])
                first = len(ties) == 1 or self.tie_break == "first"
                action = int(ties[0] if first else rng.choice(ties))
                if eps[w] and rng.random() < eps[w]:
                    action = int(rng.choice(np.flatnonzero(on_grid[w])))
                out[w] = action
            moves.append(out)
            return out

        worlds._team_gains(choose)
        return np.stack(moves, axis=1)
