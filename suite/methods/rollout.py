"""Rollout: Bertsekas's one-robot-at-a-time (multiagent) rollout with SSPG as base policy.

At each timestep the robots decide in index order. Robot i, knowing the moves robots 0..i−1 chose
this timestep, tries each of its on-grid moves; for each it *completes* the episode with the base
policy, deterministic SSPG for the whole team (robots i+1..n−1 this timestep, then every robot at
every later timestep), and keeps the move whose completion earns the most. With ``horizon=H`` the
completion stops after H timesteps (the current one included); with ``width=w`` only the w moves of
largest immediate gain are tried.

**Cost improvement.** The base policy is *sequentially consistent*: its move depends only on the
state (cells visited, where the robots are, which robot moves next), because its ties are broken
by the lowest action index. Let J_k be the best completion score found at decision k (the rewards
earned so far plus the completion's). The completion that scored J_k starts, at decision k + 1, with
the base policy's move from the new state, and that move is a candidate there, so J_{k+1} ≥ J_k.
The first score J_0 is the base policy's own episode and the last is the rollout's, so with the full
horizon and ``width=None`` (or any width: the base move has the largest immediate gain, so it is
always tried) **the rollout's episode never earns less than deterministic SSPG's on the same start
cells**. "Earns" is the team return, the sum of the env's rewards, which is the objective with
``reward="mi_gain"``; with ``eq4`` the rollout maximises the eq4 rewards, as SSPG does. A candidate replaces the base move only if it scores more than ``improve_tol`` above it,
so floating-point noise cannot make it leave the base path for nothing. ``tests/test_methods.py``
checks the guarantee on many small worlds.

The registered ``sspg`` breaks ties at random (the paper's baseline; ``tie_break="first"`` makes it
this base policy). Ties happen on symmetric worlds and, late in an episode, whenever every
neighbour of a robot is visited (all gains 0), so the guarantee is against the deterministic SSPG,
not per episode against the random one.

**Speed.** The candidate moves are copies of the GP state, advanced together
(``suite.gp.batched.BatchedPlan``): within a timestep each robot's 8 gains come from the
timestep's pending block in O(|P|·k) a cell, and the block joins the factor in one batched product
per timestep. ``decide`` plans every world it is given at once: an evaluation plays a seed's
episodes together (``act_worlds``, up to ``PLAN_EPISODES``), so each call serves the candidates
of all of them (E = episodes × candidates). A candidate's completion is not played where its
score is known: the base move's completion is the winning completion of the decision before in
the timestep (robot i's base move is the move the base policy made for it there). The base
policy's steps of a completion run as one compiled pass per world where numba is present
(``BatchedPlan.greedy``; numpy otherwise). The planner keeps its own copy of the episode's GP
state and brings it up to date from ``env.paths`` at every call, so it also picks up an episode
it did not start, and it reads nothing else of the world than its config, positions, paths and
timestep: it acts on an ``InfoSamplingEnv`` and on a world of a ``WorldBatch`` alike
(``suite.methods.imitation`` uses it as the expert inside a learner's VecEnv).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from suite.env import EnvConfig, InfoSamplingEnv
from suite.env.batch import can_vectorise
from suite.env.config import MOVES, require_int
from suite.env.env import prior_of
from suite.env.rules import move_table
from suite.gp.batched import BatchedInformationState, BatchedPlan, PlanStart
from suite.looks import Style
from suite.methods.base import Method, register
from suite.methods.symmetry import N_SYMMETRIES, SymmetricDecoding


def greedy_step(
    plan: BatchedPlan,
    cells: np.ndarray,
    robot: int,
    table: tuple[np.ndarray, np.ndarray],
    tie_tol: float,
) -> np.ndarray:
    """Deterministic SSPG's move for ``robot`` in each of E planned worlds: the on-grid move of
    largest gain, the lowest action index among gains within ``tie_tol`` of it. Moves the robot
    in ``cells`` (E, n) (flat cells) and places it on ``plan``; returns each world's reward.
    ``table`` is ``suite.env.rules.move_table`` of the grid."""
    chosen, rewards = plan.greedy(cells[:, robot], tie_tol, table)
    cells[:, robot] = chosen
    return rewards


#: the most episodes an evaluation plans together, and the memory their completions may take
PLAN_EPISODES = 16
PLAN_BYTES = 512 * 2**20


@register
class Rollout(Method):
    """:param horizon: timesteps each completion covers, the current one included (None: to the
        end of the episode, the setting of the cost-improvement guarantee).
    :param width: try only this many moves, those of largest immediate gain (None: every
        on-grid move); the base move is always among them.
    :param tie_tol: the base policy's tie tolerance (nats), as ``sspg``'s.
    :param improve_tol: a candidate must beat the base move's completion by more than this (nats).
    """

    name = "rollout"
    display = "Rollout"
    style = Style("#000000", "H", "-")  # SSPG's colour (its base policy), solid
    beyond_paper = True
    plans_ahead = True
    bench_env = "planner"
    summary = (
        "one-robot-at-a-time rollout: each move scored by completing the episode with "
        "deterministic SSPG"
    )

    def __init__(
        self,
        config: EnvConfig,
        horizon: int | None = None,
        width: int | None = None,
        tie_tol: float = 1e-12,
        improve_tol: float = 1e-9,
    ) -> None:
        super().__init__(config)
        if not can_vectorise(config):
            raise ValueError(
                "rollout needs a dense grid (at most 1024 cells) and reward mi_gain or eq4, got "
                f"{config.height}×{config.width} = {config.n_cells} cells, reward {config.reward!r}"
            )
        if horizon is not None:
            require_int("horizon", horizon, 1)
        if width is not None:
            require_int("width", width, 1, len(MOVES))
        for name, value in (("tie_tol", tie_tol), ("improve_tol", improve_tol)):
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number ≥ 0, got {value!r}")
        self.horizon = horizon
        self.width = width
        self.tie_tol = float(tie_tol)
        self.improve_tol = float(improve_tol)
        self._base: BatchedInformationState | None = None
        self._history: list[tuple[int, ...]] = []  # the cells the base state has, step by step

    # ----------------------------------------------------------------------- the GP state
    def _sync(self, env: InfoSamplingEnv) -> BatchedInformationState:
        """The planner's copy of ``env``'s GP state, brought up to ``env.timestep``."""
        cfg, width = env.config, env.width
        steps = [
            tuple(r * width + c for r, c in (path[t] for path in env.paths))
            for t in range(env.timestep + 1)
        ]  # steps[0]: start cells; steps[t]: where the robots are after t moves
        if self._base is None or self._history != steps[: len(self._history)]:
            capacity = cfg.visits_per_episode
            self._base = BatchedInformationState(prior_of(cfg), cfg.reward, 1, capacity)
            self._base.reset(np.array([steps[0]]))
            self._history = steps[:1]
        n = len(self._history)
        for cells in steps[n:]:  # a move that stays in place revisits its cell: it earns 0
            self._base.visit(np.array([cells]), np.ones((1, len(cells)), dtype=bool))
        self._history = steps
        return self._base

    def reset(self, env: InfoSamplingEnv, rng: np.random.Generator) -> None:
        super().reset(env, rng)
        self._base, self._history = None, []

    # ----------------------------------------------------------------------------- acting
    def act(self, env: InfoSamplingEnv, observations: dict[str, np.ndarray]) -> dict[str, int]:
        here = env.positions[:, 0] * env.width + env.positions[:, 1]
        team = self.decide(self._sync(env), here[None], env.timestep, env.config)[0]
        return dict(zip(env.possible_agents, team.tolist()))

    def episodes_together(self, config: EnvConfig) -> int:
        """As many episodes as keep a completion's rows (Σ and Λ, stored twice, for up to 8
        candidates an episode) within ``PLAN_BYTES``, at most ``PLAN_EPISODES``."""
        rows = 2 * 2 * len(MOVES) * config.visits_per_episode * config.n_cells * 8
        return max(1, min(PLAN_EPISODES, PLAN_BYTES // rows))

    def act_worlds(self, worlds: Any, rngs: Sequence[np.random.Generator]) -> np.ndarray:
        """The team's moves (E, n) in every world of ``worlds``, planned together (the rollout
        draws nothing: ``rngs`` is unused)."""
        positions = worlds.positions
        here = positions[..., 0] * worlds.config.width + positions[..., 1]
        return self.decide(worlds._state, here, worlds.timestep, worlds.config)

    def decide(
        self, state: BatchedInformationState, here: np.ndarray, t: int, config: EnvConfig
    ) -> np.ndarray:
        """The rollout's moves (S, n) for the robots at cells ``here`` (S, n) in each of the S
        worlds of ``state`` at timestep ``t``, every world's candidates and completions stepped
        together (E = the candidates of all S worlds per call)."""
        cfg = config
        table = move_table(cfg.height, cfg.width)
        s, n = here.shape
        last = cfg.budget_moves
        end = last if self.horizon is None else min(last, t + self.horizon)
        start = PlanStart(state, np.arange(s))
        capacity = n * (end - t)
        worlds = np.arange(s)
        actions = np.zeros((s, n), dtype=np.intp)
        decided = np.zeros((s, n), dtype=np.intp)  # cells the robots before this one move to
        # the score of the next robot's base move (its completion's return from its move on),
        # where known: the winning completion of the decision before, in this timestep
        tail, known = np.zeros(s), np.zeros(s, dtype=bool)

        workspace: dict[str, np.ndarray] = {}  # one plan alive at a time: they share rows

        def plan_from(owner: np.ndarray, i: int) -> tuple[BatchedPlan, np.ndarray]:
            """Copies of the worlds ``owner`` at the timestep's start with robots 0..i−1 moved
            to their decided cells, and the copies' robot cells."""
            plan = BatchedPlan(start, len(owner), capacity, owner, workspace)
            plan.begin_timestep(n)
            ones = np.ones((len(owner), 1), dtype=bool)
            for j in range(i):
                plan.gains(decided[owner, j, None], ones)
                plan.place(np.zeros(len(owner), dtype=np.intp))
            cells = here[owner].copy()
            cells[:, :i] = decided[owner, :i]
            return plan, cells

        for i in range(n):
            reach, on_grid = table[0][here[:, i]], table[1][here[:, i]]  # (S, 8)
            # immediate gains: the base move first, then by gain (ties by action index)
            plan, _ = plan_from(worlds, i)
            gains = np.where(on_grid, plan.gains(reach, on_grid), -np.inf)
            del plan  # its rows are the workspace's
            best = gains.max(axis=1, keepdims=True)
            base_move = np.argmax(gains >= best - self.tie_tol, axis=1)
            ranked = np.argsort(-gains, axis=1, kind="stable")
            orders = []
            for w in range(s):
                order = [int(base_move[w])] + [
                    int(m) for m in ranked[w, : on_grid[w].sum()] if m != base_move[w]
                ]
                orders.append(order if self.width is None else order[: self.width])
            sizes = np.array([len(o) for o in orders])
            choice = base_move.copy()
            # the base move's completion is the last decision's winning one (its robot i moved
            # as the base policy moves it): where that score is known it is not played again
            run = sizes > 1
            played = [(o[1:] if known[w] else o) if run[w] else [] for w, o in enumerate(orders)]
            counts = np.array([len(o) for o in played])
            if counts.sum():
                owner = np.repeat(worlds, counts)
                plan, cells = plan_from(owner, i)
                cand = reach[owner, np.concatenate(played).astype(np.intp)]
                plan.gains(cand[:, None], np.ones((len(cand), 1), dtype=bool))
                score = plan.place(np.zeros(len(cand), dtype=np.intp))
                cells[:, i] = cand
                for j in range(i + 1, n):
                    score += greedy_step(plan, cells, j, table, self.tie_tol)
                for _ in range(t + 1, end):
                    plan.end_timestep()
                    plan.begin_timestep(n)
                    for j in range(n):
                        score += greedy_step(plan, cells, j, table, self.tie_tol)
                del plan
                first = np.concatenate([[0], np.cumsum(counts)[:-1]])
            for w in range(s):
                if run[w]:
                    mine = score[first[w] : first[w] + counts[w]]
                    if known[w]:
                        mine = np.concatenate([[tail[w]], mine])
                    k = int(np.argmax(mine))
                    k = k if mine[k] > mine[0] + self.improve_tol else 0
                    choice[w] = orders[w][k]
                    tail[w], known[w] = mine[k], True
                # what the chosen completion earns after robot i's move: the base move's score
                # at the next decision
                tail[w] -= gains[w, choice[w]]
            decided[:, i] = reach[worlds, choice]
            actions[:, i] = choice
        return actions


@register
class BestKnownSearch(Method):
    """The offline search, a strong reference for each episode's best known plan (which is the
    best any method of a study reached on it, ``suite.study.checks.versus_sspg``): the rollout planner
    decoded from every image of the start cells (``suite.methods.symmetry``: the 8 symmetries of
    the square, the 4 of a rectangle), the best plan kept; with ``robot_orders=2`` each image
    also with the robots' order reversed. That is 8 rollouts an episode on a square grid (16 with
    both orders), 8 times the rollout planner's budget, and it never earns less than the rollout
    planner on the same start cells (image 0 is the rollout's own episode). Its rows carry its
    time like any method's.

    :param robot_orders: 1 (the robots in index order) or 2 (also reversed).
    :param horizon: the rollout's ``horizon``. :param width: the rollout's ``width``.
    """

    name = "search"
    display = "Search (8 symmetric rollouts)"
    style = Style("#555555", "8", ":")  # dark grey, dotted: a reference line, not a competitor
    beyond_paper = True
    plans_ahead = True
    costed_like = ("rollout", 1 / N_SYMMETRIES)
    summary = (
        "offline search: the rollout planner from each of the 8 symmetric images of the start "
        "(optionally each robot order too), the best plan kept"
    )

    def __init__(
        self,
        config: EnvConfig,
        robot_orders: int = 1,
        horizon: int | None = None,
        width: int | None = None,
    ) -> None:
        super().__init__(config)
        if robot_orders not in (1, 2):
            raise ValueError(f"robot_orders must be 1 or 2, got {robot_orders!r}")
        inner = Rollout(config, horizon, width)
        self._decoder = SymmetricDecoding(inner, n_orders=robot_orders, square=False)

    def reset(self, env: InfoSamplingEnv, rng: np.random.Generator) -> None:
        super().reset(env, rng)
        self._decoder.reset(env, rng)

    def act(self, env: InfoSamplingEnv, observations: dict[str, np.ndarray]) -> dict[str, int]:
        return self._decoder.act(env, observations)
