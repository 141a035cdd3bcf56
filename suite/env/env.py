"""InfoSamplingEnv: n robots on a grid Gaussian process, as a PettingZoo ParallelEnv.

The world of docs/DESIGN.md §1–3. Within a timestep robots move in index order and each reward is
computed after the robots before it have moved; a visited cell (by anyone) earns 0; a move off the
grid (sent by hand: every method of the suite chooses among the admissible moves each info's
``action_mask`` gives) leaves the robot in place, earns 0 and still spends budget; the episode ends when the budget
is spent, a termination (the budget left is in every observation, so the last state is terminal).
"""

from __future__ import annotations

import functools
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from suite.env.config import MOVES, EnvConfig
from suite.env.inputs import obs_mode
from suite.env.rules import (
    draw_starts,
    greedy_choice,
    move_gain_features,
    move_targets,
    observation_dim,
    observations,
    team_gain_features,
)
from suite.gp import ConditioningError, GridPrior, InformationState, mutual_information
from suite.seeding import action_space_seed, world_rng

_MOVES = np.array(MOVES, dtype=np.int64)


@functools.lru_cache(maxsize=16)
def grid_prior(
    height: int, width: int, lengthscale: float, variance: float, nugget: float
) -> GridPrior:
    """The (cached, read-only) prior of a grid; shared by every env with the same parameters."""
    return GridPrior(height, width, lengthscale, variance, nugget)


def gain_scale(prior: GridPrior) -> float:
    """The largest single-cell gain of the prior, max_y ½ log(Σ_yy Λ_yy): what the ``gains``
    input divides each move's gain by."""
    return float(np.max(0.5 * np.log(prior.covariance_diag * prior.precision_diag)))


def prior_of(config: EnvConfig) -> GridPrior:
    """The grid prior of a config."""
    return grid_prior(
        config.height, config.width, config.lengthscale, config.variance, config.nugget
    )


class InfoSamplingEnv(ParallelEnv):
    """Multi-robot information sampling on a grid GP (PettingZoo parallel API).

    :param config: the world; keyword ``overrides`` replace its fields (``EnvConfig`` defaults if
        no config is given).
    :param render_mode: ``None`` or ``"rgb_array"`` (the posterior standard deviation as an image).
    """

    metadata = {
        "name": "info_sampling_v0",
        "render_modes": ["rgb_array"],
        "is_parallelizable": True,
    }

    def __init__(
        self, config: EnvConfig | None = None, render_mode: str | None = None, **overrides: Any
    ) -> None:
        config = config or EnvConfig()
        self.config = config.replace(**overrides) if overrides else config
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        cfg = self.config
        self.height, self.width, self.n_robots = cfg.height, cfg.width, cfg.n_robots
        self.budget = cfg.budget_moves
        self.prior = prior_of(cfg)
        self.possible_agents = [f"robot_{i}" for i in range(cfg.n_robots)]
        self.agents: list[str] = []
        self._index = {agent: i for i, agent in enumerate(self.possible_agents)}
        self._state = InformationState(self.prior, cfg.reward, capacity=cfg.visits_per_episode)
        self._prior_std = float(np.sqrt(self.prior.covariance_diag[0]))
        self._gain_scale = gain_scale(self.prior)
        obs_space = spaces.Box(0.0, 1.0, shape=(observation_dim(cfg),), dtype=np.float32)
        act_space = spaces.Discrete(len(MOVES))
        self._observation_spaces = {a: obs_space for a in self.possible_agents}
        self._action_spaces = {a: act_space for a in self.possible_agents}
        self._np_random: np.random.Generator | None = None
        self.timestep = 0
        self.positions = np.zeros((cfg.n_robots, 2), dtype=np.int64)
        self.paths: list[list[tuple[int, int]]] = []
        self.returns = np.zeros(cfg.n_robots)
        self._start_cells: list[int] = []

    # ------------------------------------------------------------------------------ spaces
    def observation_space(self, agent: str) -> spaces.Box:
        return self._observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Discrete:
        return self._action_spaces[agent]

    # ------------------------------------------------------------------------------ episode
    def reset(
        self, seed: int | None = None, options: dict | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict]]:
        """Start an episode; ``seed`` seeds the start cells (``starts="random"``)."""
        obs = self.reset_team(seed)
        return {a: obs[i] for i, a in enumerate(self.agents)}, self._infos()

    def reset_team(self, seed: int | None = None) -> np.ndarray:
        """The array form of ``reset`` for learners: observations (n, d) float32."""
        if seed is not None:
            self._np_random = world_rng(seed)
            for i, agent in enumerate(self.possible_agents):
                self._action_spaces[agent].seed(action_space_seed(seed, i))
        elif self._np_random is None:
            self._np_random = world_rng(None)
        cfg = self.config
        cells = draw_starts(cfg, self._np_random)
        self.positions = np.stack(np.divmod(cells, self.width), axis=1).astype(np.int64)
        self._start_cells = [int(c) for c in cells]
        self._state.reset(self._start_cells)
        self.timestep = 0
        self.returns = np.zeros(cfg.n_robots)
        self.paths = [[(int(r), int(c))] for r, c in self.positions]
        self.agents = self.possible_agents[:]
        return self._observation_array()

    def step(
        self, actions: Mapping[str, Any]
    ) -> tuple[dict, dict[str, float], dict[str, bool], dict[str, bool], dict[str, dict]]:
        moves = self._checked_actions(actions)
        agents = self.agents
        obs, rewards, done = self.step_team(np.array(moves))
        out = (
            {a: obs[i] for i, a in enumerate(agents)},
            {a: float(rewards[i]) for i, a in enumerate(agents)},
            {a: done for a in agents},  # the budget's end is a termination (docs/DESIGN.md §1)
            {a: False for a in agents},
            self._infos(),
        )
        if done:
            self.agents = []
        return out

    def step_team(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
        """The array form of ``step`` for learners: (obs (n, d) float32, rewards (n,), done).

        ``actions`` holds one action in [0, 8) per robot, in robot order; they are not re-checked
        here (``step`` checks them). After ``done`` the caller resets the env.
        """
        if self.timestep >= self.budget:
            raise ValueError("actions: the episode is over (budget spent); call reset() first")
        target = self.positions + _MOVES[actions]
        on_grid = (
            (target[:, 0] >= 0)
            & (target[:, 0] < self.height)
            & (target[:, 1] >= 0)
            & (target[:, 1] < self.width)
        )
        self.positions[on_grid] = target[on_grid]
        cells = (target[:, 0] * self.width + target[:, 1]).tolist()
        rewards = self._state.visit_many([c if ok else None for c, ok in zip(cells, on_grid)])
        for i, path in enumerate(self.paths):
            path.append((int(self.positions[i, 0]), int(self.positions[i, 1])))
        self._state.commit()
        self.timestep += 1
        self.returns += rewards
        return self._observation_array(), rewards, self.timestep >= self.budget

    def _checked_actions(self, actions: Mapping[str, Any]) -> list[int]:
        if not self.agents and not self.paths:
            raise ValueError("actions: no episode has started; call reset() before step()")
        if not self.agents:
            raise ValueError("actions: the episode is over (budget spent); call reset() first")
        if not isinstance(actions, Mapping):
            raise ValueError(
                f"actions must be a dict agent -> action, got {type(actions).__name__}"
            )
        missing = [a for a in self.agents if a not in actions]
        extra = [a for a in actions if a not in self._index or a not in self.agents]
        if missing or extra:
            raise ValueError(
                f"actions must have exactly one entry per live agent {self.agents}; "
                f"missing {missing}, extra {extra}"
            )
        moves = []
        for agent in self.agents:
            action = actions[agent]
            value = np.asarray(action)
            if (
                value.shape != ()
                or value.dtype.kind not in "iu"
                or not 0 <= int(value) < len(MOVES)
            ):
                raise ValueError(
                    f"actions[{agent!r}] must be an integer in [0, {len(MOVES) - 1}] "
                    f"(N, NE, E, SE, S, SW, W, NW), got {action!r}"
                )
            moves.append(int(value))
        return moves

    def _target_cell(self, robot: int, action: int) -> int | None:
        """The cell ``robot`` reaches with ``action``, or None if the move leaves the grid."""
        row = int(self.positions[robot, 0] + _MOVES[action, 0])
        col = int(self.positions[robot, 1] + _MOVES[action, 1])
        if 0 <= row < self.height and 0 <= col < self.width:
            return row * self.width + col
        return None

    # ------------------------------------------------------------------------- observations
    def _observation_array(self) -> np.ndarray:
        std = visited = gains = None
        mode = obs_mode(self.config.obs_mode)
        if mode.reads_gp:
            std = (self.posterior_std() / self._prior_std)[None]
            visited = self.visited_mask()[None]
        if mode.gains == "plain":
            gains = move_gain_features(*self._gains(), self._gain_scale)[None]
        elif mode.gains == "team":
            gains = team_gain_features(*self._team_gains(), self._gain_scale)[None]
        return observations(self.config, self.positions[None], self.timestep, std, visited, gains)[
            0
        ]

    def _gains(self) -> tuple[np.ndarray, np.ndarray]:
        """Each robot's 8 move gains (n, 8) given the visited cells (0 off the grid), and the
        on-grid mask."""
        cells, ok = move_targets(self.config, self.positions)
        values = np.zeros(cells.shape)
        values[ok] = self._state.gains(cells[ok])
        return values, ok

    def _team_gains(self) -> tuple[np.ndarray, np.ndarray]:
        """Each robot's 8 move gains (n, 8) given the visited cells and the cells deterministic
        SSPG moves robots 0..i−1 to in this timestep (planned on the shared state, then undone),
        and the on-grid mask. Once the budget is spent no timestep is left to plan: then they
        are the gains given the visited cells alone (the ``gains`` input's)."""
        if self.timestep >= self.budget:
            return self._gains()
        mark = self._state.checkpoint()
        try:
            planner = StepPlanner(self)
            values = np.zeros((self.n_robots, len(MOVES)))
            ok = np.zeros((self.n_robots, len(MOVES)), dtype=bool)
            for i in range(self.n_robots):
                values[i], ok[i] = planner.gains(i), self.on_grid(i)
                planner.place(i, int(greedy_choice(values[i], ok[i])))
        finally:
            self._state.rollback(mark)
        return values, ok

    def _infos(self) -> dict[str, dict]:
        """Each live robot's cell and ``action_mask`` (PettingZoo's convention: int8, 1 for each
        admissible move, the on-grid king moves of the paper's A(v))."""
        masks = move_targets(self.config, self.positions)[1].astype(np.int8)  # every robot at once
        cells = self.positions.tolist()
        return {
            a: {"cell": (cells[i][0], cells[i][1]), "action_mask": masks[i]}
            for i, a in enumerate(self.agents)
        }

    # -------------------------------------------------------------------------- public state
    def prior_covariance(self) -> np.ndarray:
        """The prior covariance Σ (N × N, float64)."""
        return self.prior.covariance()

    def posterior_variance(self) -> np.ndarray:
        """Posterior variance σ²_{u|V} of every cell given the visited set, as a (height, width) map."""
        var = self._state.posterior_variance()
        bad = (var <= 0) & ~self._state.visited
        if np.any(bad):
            raise ConditioningError(
                f"posterior variance is not positive at {int(bad.sum())} unvisited cells "
                f"(lengthscale={self.config.lengthscale}, nugget={self.config.nugget})"
            )
        return var.reshape(self.height, self.width).copy()

    def posterior_std(self) -> np.ndarray:
        """Posterior standard deviation map (height, width)."""
        return np.sqrt(self.posterior_variance())

    def visited_mask(self) -> np.ndarray:
        """Boolean (height, width) map of the visited cells (start cells included)."""
        return self._state.visited.reshape(self.height, self.width).copy()

    @property
    def visited_cells(self) -> list[tuple[int, int]]:
        """Visited cells (row, col) in the order they were first visited."""
        return [divmod(c, self.width) for c in self._state.order]

    @property
    def start_cells(self) -> list[tuple[int, int]]:
        """This episode's start cells (row, col), robot by robot."""
        return [divmod(c, self.width) for c in self._start_cells]

    def objective(self) -> float:
        """F(V_t) − F(V_0) in nats, recomputed from scratch (whatever the reward mode)."""
        return mutual_information(self.prior, self._state.order) - mutual_information(
            self.prior, self._start_cells
        )

    def on_grid(self, robot: int) -> np.ndarray:
        """Boolean mask over the 8 actions: which keep ``robot`` on the grid."""
        target = self.positions[robot] + _MOVES
        return (
            (target[:, 0] >= 0)
            & (target[:, 0] < self.height)
            & (target[:, 1] >= 0)
            & (target[:, 1] < self.width)
        )

    @contextmanager
    def lookahead(self) -> Iterator[StepPlanner]:
        """Plan one timestep robot by robot on the shared state; undone when the block exits.

        >>> with env.lookahead() as plan:
        ...     for i in range(env.n_robots):
        ...         plan.place(i, int(np.argmax(plan.gains(i))))
        """
        if not self.agents:
            raise ValueError("lookahead: the episode is over (budget spent); call reset() first")
        mark = self._state.checkpoint()
        planner = StepPlanner(self)
        try:
            yield planner
        finally:
            self._state.rollback(mark)

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        std = self.posterior_std() / self._prior_std
        grey = (255 * std).astype(np.uint8)
        return np.repeat(grey[:, :, None], 3, axis=2)

    def close(self) -> None:
        pass


class StepPlanner:
    """Robot-by-robot lookahead within one timestep (see ``InfoSamplingEnv.lookahead``).

    Robots are placed in index order; ``gains(i)`` is the reward each action would earn robot i
    given the visited set and the robots placed before it in this timestep.
    """

    def __init__(self, env: InfoSamplingEnv) -> None:
        self._env = env
        self.next_robot = 0
        # every cell any robot could move to this timestep, prepared in one batch
        target = (env.positions[:, None, :] + _MOVES[None]).reshape(-1, 2)
        ok = (
            (target[:, 0] >= 0)
            & (target[:, 0] < env.height)
            & (target[:, 1] >= 0)
            & (target[:, 1] < env.width)
        )
        env._state.prepare(np.unique(target[ok, 0] * env.width + target[ok, 1]))

    def _check(self, robot: int) -> None:
        if robot != self.next_robot:
            raise ValueError(
                f"robot must be placed in index order: expected robot {self.next_robot}, got {robot}"
            )

    def targets(self, robot: int) -> tuple[np.ndarray, np.ndarray]:
        """Target cell index of each action and the on-grid mask (off-grid targets are -1)."""
        env = self._env
        target = env.positions[robot] + _MOVES
        ok = env.on_grid(robot)
        cells = np.where(ok, target[:, 0] * env.width + target[:, 1], -1)
        return cells, ok

    def gains(self, robot: int) -> np.ndarray:
        """Reward of each of the 8 actions for ``robot`` (0 off the grid and on visited cells)."""
        self._check(robot)
        cells, ok = self.targets(robot)
        out = np.zeros(len(MOVES))
        out[ok] = self._env._state.gains(cells[ok])
        return out

    def place(self, robot: int, action: int) -> float:
        """Move ``robot`` with ``action`` on the planning state; returns its reward."""
        self._check(robot)
        cell = self._env._target_cell(robot, int(action))
        self.next_robot += 1
        if cell is None:
            return 0.0
        return self._env._state.visit(cell)
