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

**Speed.** The E candidate moves are E copies of the GP state, advanced together
(``suite.gp.batched.BatchedPlan``): within a timestep each robot's 8 gains come from the
timestep's pending block in O(|P|·k) a cell, and the block joins the factor in one batched product
per timestep. The planner keeps its own copy of the episode's GP state and brings it up to date
from ``env.paths`` at every call, so it also picks up an episode it did not start, and it reads
nothing else of the world than its config, positions, paths and timestep: it acts on an
``InfoSamplingEnv`` and on a world of a ``WorldBatch`` alike (``suite.methods.imitation`` uses it
as the expert inside a learner's VecEnv).
"""

from __future__ import annotations

import numpy as np

from suite.env import EnvConfig, InfoSamplingEnv
from suite.env.batch import can_vectorise
from suite.env.config import MOVES, require_int
from suite.env.env import prior_of
from suite.env.rules import move_targets
from suite.gp.batched import BatchedInformationState, BatchedPlan, PlanStart
from suite.looks import Style
from suite.methods.base import Method, register
from suite.methods.symmetry import N_SYMMETRIES, SymmetricDecoding


def greedy_step(
    plan: BatchedPlan,
    positions: np.ndarray,
    robot: int,
    config: EnvConfig,
    tie_tol: float,
) -> np.ndarray:
    """Deterministic SSPG's move for ``robot`` in each of E planned worlds: the on-grid move of
    largest gain, the lowest action index among gains within ``tie_tol`` of it. Moves the robot
    in ``positions`` (E, n, 2) and places it on ``plan``; returns each world's reward."""
    cells, ok = move_targets(config, positions[:, robot])  # (E, 8)
    gains = plan.gains(cells, ok)
    masked = np.where(ok, gains, -np.inf)
    best = masked.max(axis=1, keepdims=True)
    choice = np.argmax(masked >= best - tie_tol, axis=1)  # the first of the ties
    rewards = plan.place(choice)
    chosen = cells[np.arange(len(choice)), choice]
    positions[:, robot] = np.stack(np.divmod(chosen, config.width), axis=-1)
    return rewards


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
    def _plan(
        self, base: PlanStart, env: InfoSamplingEnv, decided: list[int], n_worlds: int
    ) -> tuple[BatchedPlan, np.ndarray]:
        """E copies of the state at the timestep's start with robots ``0..len(decided)−1`` moved
        to the cells ``decided``, and their positions (E, n, 2)."""
        n, last = env.n_robots, env.budget
        end = last if self.horizon is None else min(last, env.timestep + self.horizon)
        plan = BatchedPlan(base, n_worlds, n * (end - env.timestep))
        plan.begin_timestep(n)
        positions = np.repeat(env.positions[None].copy(), n_worlds, axis=0)
        for j, cell in enumerate(decided):
            cells = np.full((n_worlds, 1), cell)
            plan.gains(cells, np.ones((n_worlds, 1), dtype=bool))
            plan.place(np.zeros(n_worlds, dtype=np.intp))
            positions[:, j] = divmod(cell, env.width)
        return plan, positions

    def act(self, env: InfoSamplingEnv, observations: dict[str, np.ndarray]) -> dict[str, int]:
        base = PlanStart(self._sync(env))
        n = env.n_robots
        t, last = env.timestep, env.budget
        end = last if self.horizon is None else min(last, t + self.horizon)
        decided: list[int] = []  # cells the robots before this one move to
        actions = {}
        for i, agent in enumerate(env.possible_agents):
            reach, on_grid = move_targets(env.config, env.positions[i])
            moves = np.flatnonzero(on_grid)
            cells = reach[moves]
            # immediate gains: the base move first, then by gain (ties by action index)
            plan, _ = self._plan(base, env, decided, 1)
            gains = plan.gains(cells[None], np.ones((1, len(cells)), dtype=bool))[0]
            best = gains.max()
            base_move = int(np.argmax(gains >= best - self.tie_tol))
            order = [base_move] + [
                int(m) for m in np.argsort(-gains, kind="stable") if m != base_move
            ]
            if self.width is not None:
                order = order[: self.width]
            if len(order) == 1:
                choice = base_move
            else:
                plan, positions = self._plan(base, env, decided, len(order))
                cand = cells[np.array(order)]
                plan.gains(cand[:, None], np.ones((len(cand), 1), dtype=bool))
                score = plan.place(np.zeros(len(cand), dtype=np.intp))
                positions[:, i] = np.stack(np.divmod(cand, env.width), axis=-1)
                for j in range(i + 1, n):
                    score += greedy_step(plan, positions, j, env.config, self.tie_tol)
                for _ in range(t + 1, end):
                    plan.end_timestep()
                    plan.begin_timestep(n)
                    for j in range(n):
                        score += greedy_step(plan, positions, j, env.config, self.tie_tol)
                k = int(np.argmax(score))
                choice = order[k] if score[k] > score[0] + self.improve_tol else base_move
            decided.append(int(cells[choice]))
            actions[agent] = int(moves[choice])
        return actions


@register
class BestKnownSearch(Method):
    """The offline search that gives each episode its best known plan: the rollout planner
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
    display = "Search (best known)"
    style = Style("#555555", "8", ":")  # dark grey, dotted: a reference line, not a competitor
    beyond_paper = True
    plans_ahead = True
    costed_like = ("rollout", 1 / N_SYMMETRIES)
    summary = (
        "offline search for the best known plan: the rollout planner from each of the 8 symmetric "
        "images of the start (optionally each robot order too), the best plan kept"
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
