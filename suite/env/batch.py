"""WorldBatch: E worlds of one config stepped together, as arrays (for batched learners).

Two implementations behind one interface, chosen when the batch is made:

- ``VectorisedWorlds`` (dense grid, reward ``mi_gain`` or ``eq4``): the worlds share one vectorised
  GP state (``suite.gp.batched``), one set of batched products per timestep for all E·n robots;
- ``EnvWorlds`` (any config): E ``InfoSamplingEnv`` stepped one after the other.

Both follow the rules of ``InfoSamplingEnv`` exactly (``suite.env.rules`` holds the shared start
and observation rules; the tests compare the two step by step).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from suite.env.config import MOVES, EnvConfig, require_int
from suite.env.env import InfoSamplingEnv, gain_scale, prior_of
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
from suite.gp import ConditioningError, compiled, mutual_information
from suite.gp.batched import BatchedInformationState, factor_block, matmul, singular
from suite.gp.prior import DENSE_CELLS
from suite.seeding import world_rng

_MOVES = np.array(MOVES, dtype=np.int64)
#: robot i's move in every world from its gains and on-grid mask, (E, 8) each → (E,)
Chooser = Callable[[int, np.ndarray, np.ndarray], np.ndarray]


def can_vectorise(config: EnvConfig) -> bool:
    """Whether ``VectorisedWorlds`` handles ``config`` (a dense prior and an exact MI reward)."""
    return config.n_cells <= DENSE_CELLS and config.reward in ("mi_gain", "eq4")


def world_batch(config: EnvConfig, n_worlds: int, vectorised: bool | None = None) -> WorldBatch:
    """E worlds of ``config``: ``VectorisedWorlds`` where the config allows it, ``EnvWorlds``
    otherwise; ``vectorised=True`` / ``False`` asks for one (True raises where it is impossible)."""
    possible = can_vectorise(config)
    if vectorised and not possible:
        raise ValueError(
            f"vectorised: needs at most {DENSE_CELLS} cells and reward mi_gain or eq4 "
            f"(got {config.n_cells} cells, reward {config.reward!r})"
        )
    use = possible if vectorised is None else vectorised
    return (VectorisedWorlds if use else EnvWorlds)(config, n_worlds)


class WorldBatch(ABC):
    """E independent worlds, reset and stepped in lockstep; every episode lasts ``budget`` steps.

    Made by ``world_batch(config, E)``: the vectorised batch where the config allows it, the
    env-by-env one otherwise.

    :param config: the world.
    :param n_worlds: E.
    """

    #: whether the worlds share one vectorised GP state
    vectorised: bool

    def __init__(self, config: EnvConfig, n_worlds: int) -> None:
        require_int("n_worlds", n_worlds, 1)
        self.config = config
        self.n_worlds = int(n_worlds)
        self.n_robots = config.n_robots
        self.budget = config.budget_moves
        self.obs_dim = observation_dim(config)

    @abstractmethod
    def reset(self, seeds: Sequence[int | None]) -> np.ndarray:
        """Reset world w with ``seeds[w]``; observations (E, n, d) float32."""

    @abstractmethod
    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
        """actions (E, n) → observations (E, n, d), rewards (E, n), done (the same for all)."""

    @property
    @abstractmethod
    def positions(self) -> np.ndarray:
        """(E, n, 2) current cells."""

    @abstractmethod
    def returns(self) -> np.ndarray:
        """(E, n) per-robot returns of the current episodes."""

    @abstractmethod
    def paths(self, w: int) -> list[list[tuple[int, int]]]:
        """Robot paths of world w's current episode, from the start cells on."""

    @abstractmethod
    def start_cells(self, w: int) -> list[tuple[int, int]]:
        """World w's start cells (row, col), robot by robot."""

    @abstractmethod
    def objective(self, w: int) -> float:
        """F(V_t) − F(V_0) of world w, recomputed from scratch."""

    @abstractmethod
    def posterior_variance(self, w: int) -> np.ndarray:
        """World w's posterior variance map (height, width)."""

    @abstractmethod
    def views(self) -> list[Any]:
        """One object per world with the read side of ``InfoSamplingEnv``'s API (``config``,
        ``budget``, ``timestep``, ``positions``, ``returns``, ``paths``, ``start_cells``,
        ``objective()``, ``posterior_variance()``, ``render()``...), for a VecEnv's ``get_attr``
        and ``env_method``."""


class EnvWorlds(WorldBatch):
    """E ``InfoSamplingEnv`` stepped one after the other (any config)."""

    vectorised = False

    def __init__(self, config: EnvConfig, n_worlds: int) -> None:
        super().__init__(config, n_worlds)
        self.worlds = [InfoSamplingEnv(config) for _ in range(self.n_worlds)]

    def reset(self, seeds: Sequence[int | None]) -> np.ndarray:
        return np.stack([w.reset_team(seed) for w, seed in zip(self.worlds, seeds)])

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
        actions = np.asarray(actions, dtype=np.int64)
        obs = np.empty((self.n_worlds, self.n_robots, self.obs_dim), dtype=np.float32)
        rewards = np.empty((self.n_worlds, self.n_robots))
        done = False
        for w, world in enumerate(self.worlds):
            obs[w], rewards[w], done = world.step_team(actions[w])
        return obs, rewards, done

    @property
    def positions(self) -> np.ndarray:
        return np.stack([w.positions for w in self.worlds])

    def returns(self) -> np.ndarray:
        return np.stack([w.returns for w in self.worlds])

    def paths(self, w: int) -> list[list[tuple[int, int]]]:
        return [list(p) for p in self.worlds[w].paths]

    def start_cells(self, w: int) -> list[tuple[int, int]]:
        return self.worlds[w].start_cells

    def objective(self, w: int) -> float:
        return self.worlds[w].objective()

    def posterior_variance(self, w: int) -> np.ndarray:
        return self.worlds[w].posterior_variance()

    def views(self) -> list[Any]:
        return list(self.worlds)


class VectorisedWorlds(WorldBatch):
    """E worlds on one vectorised GP state (dense grid, reward ``mi_gain`` or ``eq4``)."""

    vectorised = True

    def __init__(self, config: EnvConfig, n_worlds: int) -> None:
        super().__init__(config, n_worlds)
        self._rngs: list[np.random.Generator | None] = [None] * self.n_worlds
        self.prior = prior_of(config)
        self._state = BatchedInformationState(
            self.prior, config.reward, self.n_worlds, config.visits_per_episode
        )
        self._prior_std = float(np.sqrt(self.prior.covariance_diag[0]))
        self._gain_scale = gain_scale(self.prior)
        self._paths = np.zeros((self.n_worlds, self.budget + 1, self.n_robots, 2), np.int64)
        self._positions = np.zeros((self.n_worlds, self.n_robots, 2), np.int64)
        self._returns = np.zeros((self.n_worlds, self.n_robots))
        self._starts = np.zeros((self.n_worlds, self.n_robots), np.int64)
        self._timestep = 0
        self._views = [WorldView(self, w) for w in range(self.n_worlds)]

    def reset(self, seeds: Sequence[int | None]) -> np.ndarray:
        return self.reset_to(self.draw_starts(seeds))

    def draw_starts(self, seeds: Sequence[int | None]) -> np.ndarray:
        """(E, n) each world's next start cells, drawn from its generator (reseeded where
        ``seeds`` gives a seed) exactly as ``reset`` draws them; nothing else changes."""
        starts = np.empty((self.n_worlds, self.n_robots), dtype=np.int64)
        for w, seed in enumerate(seeds):  # the same draws as InfoSamplingEnv.reset
            if seed is not None:
                self._rngs[w] = world_rng(seed)
            elif self._rngs[w] is None:
                self._rngs[w] = world_rng(None)
            rng = self._rngs[w]
            assert rng is not None
            starts[w] = draw_starts(self.config, rng)
        return starts

    def reset_to(self, starts: np.ndarray) -> np.ndarray:
        """Start every world's episode from the given start cells (E, n) (flat indices, robot
        order; each world's on distinct cells), whatever the start rule; its observations."""
        starts = np.asarray(starts, dtype=np.int64)
        if starts.shape != (self.n_worlds, self.n_robots):
            raise ValueError(
                f"starts must be (n_worlds, n_robots) = ({self.n_worlds}, {self.n_robots}) flat "
                f"cells, got shape {starts.shape}"
            )
        if starts.min() < 0 or starts.max() >= self.config.n_cells:
            raise ValueError(f"starts must be cells in [0, {self.config.n_cells - 1}]")
        if any(len(set(row)) != self.n_robots for row in starts.tolist()):
            raise ValueError("starts: the robots of a world must start on distinct cells")
        self._starts = starts
        self._positions = np.stack(np.divmod(starts, self.config.width), axis=-1)
        self._state.reset(starts)
        self._timestep = 0
        self._returns = np.zeros((self.n_worlds, self.n_robots))
        self._paths[:, 0] = self._positions
        return self._observations()

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
        actions = np.asarray(actions, dtype=np.int64)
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

    def _team_gains(self, choose: Chooser | None = None) -> tuple[np.ndarray, np.ndarray]:
        """As ``InfoSamplingEnv._team_gains``, for all worlds at once: each robot's 8 move gains
        (E, n, 8) given the visited cells and deterministic SSPG's moves for the robots before it
        in this timestep, and the on-grid mask.

        Only the 8n candidate cells U of the timestep matter (every cell SSPG places is one of
        them), so each conditioner's matrix given the visits S is needed on U × U alone:
        C = M_UU − V_Uᵀ V_U from the tracked whitened rows V (O(k · 64n²) per world, not the
        O(k · N²) of a whole ``PlanStart``). Robot i's gains are then, with P the cells placed
        before it in the timestep (a cell that earns nothing a unit row, as in
        ``BatchedConditioner.push``) and L_P the Cholesky factor of C_PP,
        c_u(S ∪ P) = c_u(S) − ‖L_P⁻¹ C_P,u‖², for Σ (and Λ for ``mi_gain``), exactly as
        ``BatchedPlan.gains`` gives them.

        ``choose(i, gains, on_grid)`` ((E, 8) each) gives robot i's move in every world, placed
        before robot i + 1's gains are computed: deterministic SSPG's (``greedy_choice``) by
        default; ``suite.episodes.play_baseline`` hands it SSPG with random ties and ε-exploration."""
        cfg, n, e = self.config, self.config.n_robots, self.n_worlds
        cells, ok = move_targets(cfg, self._positions)  # (E, n, 8)
        if self._timestep >= self.budget:  # nothing left to plan: the gains input's
            return self._state.gains(cells, ok), ok
        state = self._state
        cond = state.conditioner  # Σ's worlds, then Λ's for mi_gain
        m = len(MOVES)
        u = cells.reshape(e, n * m)  # the candidate cells U (0 off the grid; never read then)
        k = cond.n_matrices
        uu = np.concatenate([u] * k)  # (K·E, 8n)
        if compiled.ENABLED:  # the same gathers, row by row (suite.gp.compiled)
            vu = np.empty((k * e, cond.k, n * m))
            compiled.columns(cond._v, cond.k, uu, vu)
            prior = np.empty((k * e, n * m, n * m))
            compiled.block(cond._flat, cond._which, uu, prior)
        else:
            vu = np.take_along_axis(cond._v[:, : cond.k], uu[:, None, :], axis=2)  # (K·E, k, 8n)
            prior = cond.matrices[cond._which[:, None, None], uu[:, :, None], uu[:, None, :]]
        block = prior - matmul(vu.transpose(0, 2, 1), vu)  # (K·E, 8n, 8n)
        diag = np.take_along_axis(cond.diag, uu, axis=1)  # (K·E, 8n)
        rows = np.arange(k * e)
        worlds = np.arange(e)
        visited = state.visited
        values = np.zeros(cells.shape)
        placed = np.zeros((e, n), dtype=np.intp)  # local index in U of each earlier placement
        placed_fresh = np.zeros((e, n), dtype=bool)
        for i in range(n):
            cand, on = cells[:, i], ok[:, i]  # (E, 8)
            fresh = on & ~visited[worlds[:, None], cand]
            if i:  # a cell an earlier robot took in this timestep earns nothing
                earlier = np.take_along_axis(u, placed[:, :i], axis=1)  # their cells
                taken = (cand[:, :, None] == earlier[:, None, :]) & placed_fresh[:, None, :i]
                fresh &= ~taken.any(axis=2)
            local = np.arange(i * m, (i + 1) * m)
            var = diag[:, local]  # (K·E, 8)
            if i:
                p, pf = np.tile(placed[:, :i], (k, 1)), np.tile(placed_fresh[:, :i], (k, 1))
                pp = block[rows[:, None, None], p[:, :, None], p[:, None, :]]
                chol, _ = factor_block(pp, pf, "a lookahead", state.covariance._describe)
                cross = block[rows[:, None, None], p[:, :, None], local[None, None, :]]
                x = np.linalg.solve(chol, cross * pf[:, :, None])
                var = var - np.einsum("wbm,wbm->wm", x, x)
            both = np.tile(fresh, (k, 1))
            if not np.all((var > 0) | ~both):
                raise singular("a lookahead", state.covariance._describe)
            lam = var[e:] if k == 2 else self.prior.precision_diag[cand]
            product = np.where(fresh, var[:e] * lam, 1.0)
            values[:, i] = np.where(fresh, 0.5 * np.log(product), 0.0)
            choice = (
                greedy_choice(values[:, i], on) if choose is None else choose(i, values[:, i], on)
            )
            placed[:, i] = i * m + choice
            placed_fresh[:, i] = fresh[worlds, choice]
        return values, ok

    def _observations(self) -> np.ndarray:
        cfg = self.config
        std = visited = None
        mode = obs_mode(cfg.obs_mode)
        if mode.reads_gp:
            e = self.n_worlds
            var = self._state.posterior_variance().reshape(e, cfg.height, cfg.width)
            visited = self._state.visited.reshape(e, cfg.height, cfg.width)
            bad = (var <= 0) & ~visited
            if np.any(bad):  # as the env checks it (InfoSamplingEnv.posterior_variance)
                raise ConditioningError(
                    f"posterior variance is not positive at {int(bad.sum())} unvisited cells "
                    f"(lengthscale={cfg.lengthscale}, nugget={cfg.nugget})"
                )
            std = np.sqrt(np.where(visited, 0.0, var)) / self._prior_std
        gains = None
        if mode.gains == "plain":
            cells, ok = move_targets(cfg, self._positions)
            gains = move_gain_features(self._state.gains(cells, ok), ok, self._gain_scale)
        elif mode.gains == "team":
            gains = team_gain_features(*self._team_gains(), self._gain_scale)
        return observations(cfg, self._positions, self._timestep, std, visited, gains)

    def take(self, worlds: Sequence[int] | np.ndarray) -> VectorisedWorlds:
        """A new batch whose world j is a copy of this batch's world ``worlds[j]`` in the middle
        of its episode (GP state, positions, paths, returns; a world may be taken several times),
        to be stepped on from there; this batch is unchanged. A copy's next ``reset`` draws from
        a fresh generator."""
        worlds = np.asarray(worlds, dtype=np.intp)
        if worlds.ndim != 1 or len(worlds) == 0:
            raise ValueError(f"worlds must be a non-empty list of world indices, got {worlds!r}")
        if worlds.min() < 0 or worlds.max() >= self.n_worlds:
            raise ValueError(f"worlds must be indices in [0, {self.n_worlds - 1}]")
        new = object.__new__(VectorisedWorlds)
        new.__dict__.update(self.__dict__)
        new.n_worlds = len(worlds)
        new._rngs = [None] * new.n_worlds
        new._state = self._state.take(worlds)
        new._paths = self._paths[worlds]
        new._positions = self._positions[worlds]
        new._returns = self._returns[worlds]
        new._starts = self._starts[worlds]
        new._views = [WorldView(new, w) for w in range(new.n_worlds)]
        return new

    @property
    def positions(self) -> np.ndarray:
        return self._positions.copy()

    def returns(self) -> np.ndarray:
        return self._returns.copy()

    def paths(self, w: int) -> list[list[tuple[int, int]]]:
        steps = self._paths[w, : self._timestep + 1]
        return [[(int(r), int(c)) for r, c in steps[:, i]] for i in range(self.n_robots)]

    def start_cells(self, w: int) -> list[tuple[int, int]]:
        return [(int(r), int(c)) for r, c in self._paths[w, 0]]

    def objective(self, w: int) -> float:
        visited = np.flatnonzero(self._state.visited[w])
        return mutual_information(self.prior, visited) - mutual_information(
            self.prior, self._starts[w]
        )

    def posterior_variance(self, w: int) -> np.ndarray:
        return (
            self._state.posterior_variance()[w]
            .reshape(self.config.height, self.config.width)
            .copy()
        )

    def views(self) -> list[Any]:
        return list(self._views)

    @property
    def timestep(self) -> int:
        """Moves made in the current episodes (the same in every world)."""
        return self._timestep

    def posterior_std_maps(self) -> np.ndarray:
        """(E, height, width) posterior standard deviation of every world."""
        var = self._state.posterior_variance().reshape(
            self.n_worlds, self.config.height, self.config.width
        )
        return np.sqrt(np.maximum(var, 0.0))


class WorldView:
    """World w of a ``VectorisedWorlds``, read like an ``InfoSamplingEnv`` (attributes set on a
    view, e.g. ``render_mode``, stay on the view)."""

    def __init__(self, batch: VectorisedWorlds, w: int) -> None:
        self._batch, self._w = batch, w
        cfg = batch.config
        self.config = cfg
        self.height, self.width, self.n_robots = cfg.height, cfg.width, cfg.n_robots
        self.budget = cfg.budget_moves
        self.possible_agents = [f"robot_{i}" for i in range(cfg.n_robots)]
        self.render_mode: str | None = None

    @property
    def timestep(self) -> int:
        return self._batch.timestep

    @property
    def positions(self) -> np.ndarray:
        return self._batch.positions[self._w]

    @property
    def returns(self) -> np.ndarray:
        return self._batch.returns()[self._w]

    @property
    def paths(self) -> list[list[tuple[int, int]]]:
        return self._batch.paths(self._w)

    @property
    def start_cells(self) -> list[tuple[int, int]]:
        return self._batch.start_cells(self._w)

    def objective(self) -> float:
        return self._batch.objective(self._w)

    def posterior_variance(self) -> np.ndarray:
        return self._batch.posterior_variance(self._w)

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        std = self._batch.posterior_std_maps()[self._w] / self._batch._prior_std
        grey = (255 * np.clip(std, 0.0, 1.0)).astype(np.uint8)
        return np.repeat(grey[:, :, None], 3, axis=2)

    def close(self) -> None:
        pass
