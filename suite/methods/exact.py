"""The exact optimum as a method: each episode solved by branch and bound (``suite.exact``) from
its start cells, the rollout planner's plan as the first incumbent, then played move by move
through the env like any method's plan, so its rows' objective is the env's own score of it.

It is a reference, not a competitor: its cells are the ``optimality`` study's optimum of each
episode, which every other method of that study is divided by. A proof that runs past
``time_limit`` seconds (or ``node_limit`` nodes) plays the best plan found, and its rows say
``proven`` False with the certified bound the search reached (``suite.exact.Solution``).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from suite.env import EnvConfig, InfoSamplingEnv
from suite.env.config import MOVES
from suite.exact import Solution, check_solvable, solve
from suite.looks import Style
from suite.methods.base import Method, register
from suite.methods.rollout import Rollout

#: the move index of each (drow, dcol)
_MOVE_OF = {move: a for a, move in enumerate(MOVES)}


def plan_of(config: EnvConfig, paths: list[list[tuple[int, int]]]) -> np.ndarray:
    """The (T, n) action indices of the robots' ``paths`` (each start cell first)."""
    return np.array(
        [
            [_MOVE_OF[(p[t + 1][0] - p[t][0], p[t + 1][1] - p[t][1])] for p in paths]
            for t in range(config.budget_moves)
        ],
        dtype=np.int64,
    ).reshape(config.budget_moves, config.n_robots)


def rollout_plan(config: EnvConfig, starts: list[tuple[int, int]]) -> np.ndarray:
    """The rollout planner's plan from ``starts`` (deterministic: its base breaks ties by the
    lowest action index)."""
    world = config.replace(starts=[list(s) for s in starts])
    env = InfoSamplingEnv(world)
    planner = Rollout(world)
    env.reset(seed=0)
    planner.reset(env, np.random.default_rng(0))
    observations: dict[str, Any] = {}
    while env.agents:
        observations, *_ = env.step(planner.act(env, observations))
    return plan_of(world, env.paths)


@register
class ExactOptimum(Method):
    """Each episode's optimum by branch and bound (the module's docstring).

    :param time_limit: seconds a proof may take (then the best plan found is played).
    :param node_limit: nodes a proof may expand (None: no limit).
    """

    name = "exact"
    display = "Optimum (branch and bound)"
    style = Style("#2f2f2f", "_", "-")  # a flat bar: the ceiling every method is divided by
    beyond_paper = True
    plans_ahead = True
    costed_like = ("rollout", 0.5)
    summary = (
        "the exact optimum of each episode by branch and bound over the team's moves "
        "(the rollout planner's plan as first incumbent); a reference"
    )
    #: the optimality runner adds ``proof_columns`` to each episode's rows
    proves: ClassVar[bool] = True

    def __init__(
        self, config: EnvConfig, time_limit: float = 600.0, node_limit: int | None = None
    ) -> None:
        super().__init__(config)
        if not (isinstance(time_limit, (int, float)) and time_limit > 0):
            raise ValueError(f"time_limit must be a positive number of seconds, got {time_limit!r}")
        if node_limit is not None and not (isinstance(node_limit, int) and node_limit > 0):
            raise ValueError(f"node_limit must be a positive integer or None, got {node_limit!r}")
        self.time_limit = float(time_limit)
        self.node_limit = node_limit
        self._plan = np.zeros((0, config.n_robots), dtype=np.int64)
        #: each episode's proof, in the order played
        self.proofs: list[Solution] = []

    def reset(self, env: InfoSamplingEnv, rng: np.random.Generator) -> None:
        super().reset(env, rng)
        starts = [(int(r), int(c)) for r, c in (p[0] for p in env.paths)]
        check_solvable(env.config, starts)
        first = rollout_plan(env.config, starts)
        found = solve(
            env.config,
            starts,
            incumbent=first,
            node_limit=self.node_limit,
            time_limit=self.time_limit,
        )
        self.proofs.append(found)
        self._plan = found.plan

    def act(self, env: InfoSamplingEnv, observations: dict[str, np.ndarray]) -> dict[str, int]:
        moves = self._plan[env.timestep]
        return {agent: int(moves[int(agent.split("_")[1])]) for agent in env.agents}

    @staticmethod
    def proof_columns(proof: Solution) -> dict[str, Any]:
        """The columns an episode's rows get from its proof."""
        return {
            "proven": bool(proof.proven),
            "proof_bound": float(proof.bound),
            "proof_nodes": int(proof.nodes),
            "proof_seconds": float(proof.seconds),
            "incumbent": float(proof.incumbent),
        }
