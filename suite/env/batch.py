"""WorldBatch: E worlds of one config stepped together, as arrays (for batched learners).

On a dense grid with reward ``mi_gain`` or ``eq4`` the worlds share one vectorised GP state
(``suite.gp.batched``): one set of batched products per timestep for all E·n robots. Otherwise it
steps E ``InfoSamplingEnv`` one after the other. Both follow the rules of ``InfoSamplingEnv``
exactly (the tests compare them step by step).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from suite.env.config import MOVES, EnvConfig, require_int
from suite.env.env import InfoSamplingEnv, prior_of
from suite.gp import ConditioningError, mutual_information
from suite.gp.batched import BatchedInformationState
from suite.gp.prior import DENSE_CELLS

_MOVES = np.array(MOVES, dtype=np.int64)


class WorldBatch:
    """E independent worlds, reset and stepped in lockstep; every episode lasts ``budget`` steps.

    :param config: the world.
    :param n_worlds: E.
    :param vectorised: use the batched GP state where the grid allows it (None: when possible).
    """

    def __init__(self, config: EnvConfig, n_worlds: int, vectorised: bool | None = None) -> None:
        require_int("n_worlds", n_worlds, 1)
        self.config = config
        self.n_worlds = int(n_worlds)
        self.n_robots = config.n_robots
        self.budget = config.budget_moves
        possible = config.n_cells <= DENSE_CELLS and config.reward in ("mi_gain", "eq4")
        if vectorised and not possible:
            raise ValueError(
                f"vectorised: needs at most {DENSE_CELLS} cells and reward mi_gain or eq4 "
                f"(got {config.n_cells} cells, reward {config.reward!r})"
            )
        self.vectorised = possible if vectorised is None else vectorised
        probe = InfoSamplingEnv(config)
        self.obs_dim = int(probe.observation_space("robot_0").shape[0])
        self._rngs: list[np.random.Generator | None] = [None] * self.n_worlds
        if self.vectorised:
            self.worlds: list[InfoSamplingEnv] = []
            self.prior = prior_of(config)
            self._state = BatchedInformationState(
                self.prior, config.reward, self.n_worlds, self.n_robots * (self.budget + 1)
            )
            self._prior_std = float(np.sqrt(self.prior.covariance_diag[0]))
            self._paths = np.zeros((self.n_worlds, self.budget + 1, self.n_robots, 2), np.int64)
            self._positions = np.zeros((self.n_worlds, self.n_robots, 2), np.int64)
            self._returns = np.zeros((self.n_worlds, self.n_robots))
            self._timestep = 0
        else:
            self.worlds = [InfoSamplingEnv(config) for _ in range(self.n_worlds)]

    # ------------------------------------------------------------------------------ episode
    def reset(self, seeds: Sequence[int | None]) -> np.ndarray:
        """Reset world w with ``seeds[w]``; observations (E, n, d) float32."""
        if not self.vectorised:
            return np.stack([w.reset_team(seed) for w, seed in zip(self.worlds, seeds)])
        cfg = self.config
        starts = np.empty((self.n_worlds, self.n_robots), dtype=np.int64)
        for w, seed in enumerate(seeds):
            if cfg.starts == "random":  # the same draw as InfoSamplingEnv.reset
                if seed is not None:
                    self._rngs[w] = np.random.default_rng(seed)
                elif self._rngs[w] is None:
                    self._rngs[w] = np.random.default_rng()
                rng = self._rngs[w]
                assert rng is not None
                starts[w] = rng.choice(cfg.n_cells, size=cfg.n_robots, replace=False)
            elif cfg.starts == "fixed":
                starts[w] = np.random.default_rng(cfg.start_seed).choice(
                    cfg.n_cells, size=cfg.n_robots, replace=False
                )
            else:
                assert not isinstance(cfg.starts, str)
                starts[w] = [r * cfg.width + c for r, c in cfg.starts]
        self._starts = starts
        self._positions = np.stack(np.divmod(starts, cfg.width), axis=-1)
        self._state.reset(starts)
        self._timestep = 0
        self._returns = np.zeros((self.n_worlds, self.n_robots))
        self._paths[:, 0] = self._positions
        return self._observations()

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
        """actions (E, n) → observations (E, n, d), rewards (E, n), done (the same for all)."""
        actions = np.asarray(actions, dtype=np.int64)
        if not self.vectorised:
            obs = np.empty((self.n_worlds, self.n_robots, self.obs_dim), dtype=np.float32)
            rewards = np.empty((self.n_worlds, self.n_robots))
            done = False
            for w, world in enumerate(self.worlds):
                obs[w], rewards[w], done = world.step_team(actions[w])
            return obs, rewards, done
        if self._timestep >= self.budget:
            raise ValueError("actions: the episodes are over (budget spent); call reset() first")
        cfg = self.config
        target = self._positions + _MOVES[actions]
        on_grid = (
            (target[..., 0] >= 0)
            & (target[..., 0] < cfg.height)
            & (target[..., 1] >= 0)
            & (target[..., 1] < cfg.width)
        )
        self._positions = np.where(on_grid[..., None], target, self._positions)
        rewards = self._state.visit(target[..., 0] * cfg.width + target[..., 1], on_grid)
        self._timestep += 1
        self._paths[:, self._timestep] = self._positions
        self._returns += rewards
        return self._observations(), rewards, self._timestep >= self.budget

    def _observations(self) -> np.ndarray:
        cfg = self.config
        scale = np.array([max(cfg.height - 1, 1), max(cfg.width - 1, 1)], dtype=np.float64)
        e, n = self.n_worlds, self.n_robots
        left = (self.budget - self._timestep) / self.budget
        parts = [self._positions / scale, np.full((e, n, 1), left)]
        if cfg.obs_mode != "paper":
            var = self._state.posterior_variance().reshape(e, cfg.height, cfg.width)
            visited = self._state.visited.reshape(e, cfg.height, cfg.width)
            bad = (var <= 0) & ~visited
            if np.any(bad):  # as the env checks it (InfoSamplingEnv.posterior_variance)
                raise ConditioningError(
                    f"posterior variance is not positive at {int(bad.sum())} unvisited cells "
                    f"(lengthscale={cfg.lengthscale}, nugget={cfg.nugget})"
                )
            std = np.sqrt(np.where(visited, 0.0, var)) / self._prior_std
            if cfg.obs_mode == "local":
                k = cfg.patch_radius
                size = 2 * k + 1
                vis = self._state.visited.reshape(e, cfg.height, cfg.width).astype(np.float64)
                std_pad = np.pad(std, ((0, 0), (k, k), (k, k)))
                vis_pad = np.pad(vis, ((0, 0), (k, k), (k, k)))
                off = np.arange(size)
                rows = self._positions[..., 0][..., None, None] + off[:, None]  # (E, n, s, 1)
                cols = self._positions[..., 1][..., None, None] + off[None, :]  # (E, n, 1, s)
                worlds = np.arange(e)[:, None, None, None]
                parts += [
                    std_pad[worlds, rows, cols].reshape(e, n, -1),
                    vis_pad[worlds, rows, cols].reshape(e, n, -1),
                ]
            else:
                parts.append(np.broadcast_to(std.reshape(e, 1, -1), (e, n, cfg.n_cells)))
        return np.concatenate(parts, axis=-1).astype(np.float32)

    # ------------------------------------------------------------------------- per world
    @property
    def positions(self) -> np.ndarray:
        """(E, n, 2) current cells."""
        if not self.vectorised:
            return np.stack([w.positions for w in self.worlds])
        return self._positions.copy()

    def returns(self) -> np.ndarray:
        """(E, n) per-robot returns of the current episodes."""
        if not self.vectorised:
            return np.stack([w.returns for w in self.worlds])
        return self._returns.copy()

    def paths(self, w: int) -> list[list[tuple[int, int]]]:
        """Robot paths of world w's current episode, from the start cells on."""
        if not self.vectorised:
            return [list(p) for p in self.worlds[w].paths]
        steps = self._paths[w, : self._timestep + 1]
        return [[(int(r), int(c)) for r, c in steps[:, i]] for i in range(self.n_robots)]

    def start_cells(self, w: int) -> list[tuple[int, int]]:
        """World w's start cells (row, col), robot by robot."""
        if not self.vectorised:
            return self.worlds[w].start_cells
        return [(int(r), int(c)) for r, c in self._paths[w, 0]]

    def objective(self, w: int) -> float:
        """F(V_t) − F(V_0) of world w, recomputed from scratch."""
        if not self.vectorised:
            return self.worlds[w].objective()
        visited = np.flatnonzero(self._state.visited[w])
        return mutual_information(self.prior, visited) - mutual_information(
            self.prior, self._starts[w]
        )

    def posterior_variance(self, w: int) -> np.ndarray:
        """World w's posterior variance map (height, width)."""
        if not self.vectorised:
            return self.worlds[w].posterior_variance()
        return (
            self._state.posterior_variance()[w]
            .reshape(self.config.height, self.config.width)
            .copy()
        )
