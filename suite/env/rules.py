"""The rules both world implementations share: where robots start and what each one observes.

``InfoSamplingEnv`` (one world) and ``WorldBatch`` (E worlds in lockstep) call these, so the two
cannot drift apart; the tests still compare them step by step.
"""

from __future__ import annotations

import functools

import numpy as np

from suite.env.config import MOVES, EnvConfig
from suite.env.inputs import obs_mode
from suite.seeding import fixed_start_rng


def draw_starts(config: EnvConfig, rng: np.random.Generator) -> np.ndarray:
    """One world's start cells as flat indices (robot order): ``rng`` draws them without
    replacement for ``starts="random"``; ``"fixed"`` draws them from ``start_seed`` alone; an explicit
    list gives them."""
    if config.starts == "random":
        return rng.choice(config.n_cells, size=config.n_robots, replace=False)
    if config.starts == "fixed":
        return fixed_start_rng(config.start_seed).choice(
            config.n_cells, size=config.n_robots, replace=False
        )
    assert not isinstance(config.starts, str)
    return np.array([r * config.width + c for r, c in config.starts], dtype=np.int64)


def observation_dim(config: EnvConfig) -> int:
    """Length of one robot's observation: own cell (2), budget left (1) and the blocks of its
    input (``suite.env.inputs``: two (2k+1)² patches, the whole map, the 8 moves' gains)."""
    return obs_mode(config.obs_mode).dim(config)


def observations(
    config: EnvConfig,
    positions: np.ndarray,
    timestep: int,
    std: np.ndarray | None = None,
    visited: np.ndarray | None = None,
    gains: np.ndarray | None = None,
) -> np.ndarray:
    """Every robot's observation in E worlds, (E, n, d) float32.

    :param positions: (E, n, 2) cells (row, col).
    :param timestep: moves made so far (the same in every world).
    :param std: (E, height, width) posterior standard deviation over the prior's (0 at visited
        cells); needed for an input with patches or the global map.
    :param visited: (E, height, width) visited cells; needed for an input with patches.
    :param gains: (E, n, 8) each robot's move features (``move_gain_features`` or
        ``team_gain_features``); needed for an input with gains.
    """
    cfg = config
    mode = obs_mode(cfg.obs_mode)
    e, n = positions.shape[:2]
    scale = np.array([max(cfg.height - 1, 1), max(cfg.width - 1, 1)], dtype=np.float64)
    left = (cfg.budget_moves - timestep) / cfg.budget_moves
    parts = [positions / scale, np.full((e, n, 1), left)]
    if mode.patches:
        assert std is not None and visited is not None
        k = cfg.patch_radius
        size = 2 * k + 1
        std_pad = np.pad(std, ((0, 0), (k, k), (k, k)))
        vis_pad = np.pad(visited.astype(np.float64), ((0, 0), (k, k), (k, k)))
        off = np.arange(size)
        rows = positions[..., 0][..., None, None] + off[:, None]  # (E, n, s, 1)
        cols = positions[..., 1][..., None, None] + off[None, :]  # (E, n, 1, s)
        worlds = np.arange(e)[:, None, None, None]
        parts += [
            std_pad[worlds, rows, cols].reshape(e, n, -1),
            vis_pad[worlds, rows, cols].reshape(e, n, -1),
        ]
    if mode.global_map:
        assert std is not None
        parts.append(np.broadcast_to(std.reshape(e, 1, -1), (e, n, cfg.n_cells)))
    if mode.gains is not None:
        assert gains is not None
        parts.append(gains)
    return np.concatenate(parts, axis=-1).astype(np.float32)


def move_targets(config: EnvConfig, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The cell each of the 8 moves of every robot reaches, (E, n, 8) flat indices (0 where the
    move leaves the grid), and the on-grid mask: two lookups in ``move_table``."""
    positions = np.asarray(positions)
    cells, ok = move_table(config.height, config.width)
    here = positions[..., 0] * config.width + positions[..., 1]
    return cells[here], ok[here]


@functools.lru_cache(maxsize=64)
def move_table(height: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    """For every cell of a height × width grid, the cell each of the 8 moves reaches, (N, 8)
    flat indices (0 where the move leaves the grid), and the on-grid mask (read-only)."""
    rows, cols = np.divmod(np.arange(height * width), width)
    target = np.stack([rows, cols], axis=-1)[:, None, :] + np.array(MOVES)  # (N, 8, 2)
    ok = (
        (target[..., 0] >= 0)
        & (target[..., 0] < height)
        & (target[..., 1] >= 0)
        & (target[..., 1] < width)
    )
    cells = np.where(ok, target[..., 0] * width + target[..., 1], 0)
    cells.flags.writeable = ok.flags.writeable = False
    return cells, ok


def move_gain_features(gains: np.ndarray, ok: np.ndarray, scale: float) -> np.ndarray:
    """The ``gains`` input: each move's one-step gain (given the cells visited so far, not the
    moves other robots make in the same timestep) over ``scale``, the prior's largest single-cell
    gain max_y ½ log(Σ_yy Λ_yy); 0 off the grid and on visited cells, and a loss (late in an
    episode a visit can lower the objective) shown as 0, so every value lies in [0, 1]."""
    return np.clip(np.where(ok, gains, 0.0) / scale, 0.0, 1.0)


def team_gain_features(gains: np.ndarray, ok: np.ndarray, scale: float) -> np.ndarray:
    """The ``team_gains`` input: each move's one-step gain given the cells visited so far and
    the moves deterministic SSPG gives the robots before this one in the same timestep, squashed
    into (0, 1) by ½ (1 + tanh(gain / ``scale``)), 0 off the grid. The squash is strictly
    increasing, so, unlike the clipped ``gains`` input, it keeps the order of every pair of
    on-grid moves (a loss below a visited cell's 0, a gain past the prior's best single-cell gain
    above it): the move of largest feature is deterministic SSPG's move, up to float32 ties."""
    return np.where(ok, 0.5 * (1.0 + np.tanh(gains / scale)), 0.0)


#: gains within this of the best (nats) are ties, broken by the lowest action index (as
#: deterministic SSPG, ``sspg`` with ``tie_break="first"``, breaks them)
GREEDY_TIE_TOL = 1e-12


def greedy_choice(gains: np.ndarray, ok: np.ndarray) -> np.ndarray:
    """Deterministic SSPG's move from each row of ``gains`` (…, 8): the on-grid move of largest
    gain, the lowest action index among those within ``GREEDY_TIE_TOL`` of it."""
    masked = np.where(ok, gains, -np.inf)
    best = masked.max(axis=-1, keepdims=True)
    return np.argmax(masked >= best - GREEDY_TIE_TOL, axis=-1)
