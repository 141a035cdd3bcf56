"""The certified upper bound against brute force over every team path on tiny worlds."""

import itertools

import numpy as np
import pytest

from suite.bounds import objective_of_cells, reachable_cells, upper_bound
from suite.env import MOVES, EnvConfig
from suite.evaluate import evaluate

TINY = [
    (EnvConfig(height=3, width=3, n_robots=1, budget=3, starts=[(1, 1)]), 1),
    (EnvConfig(height=3, width=4, n_robots=2, budget=2, starts=[(0, 0), (2, 3)]), 2),
    (
        EnvConfig(
            height=4, width=4, n_robots=1, budget=4, starts=[(0, 0)], lengthscale=1.8, nugget=1e-5
        ),
        1,
    ),
    (
        EnvConfig(
            height=2, width=5, n_robots=2, budget=2, starts=[(0, 2), (1, 2)], lengthscale=0.6
        ),
        2,
    ),
]


def _best_by_brute_force(config):
    """Max objective over every joint action sequence (off-grid moves stay put)."""
    starts = [r * config.width + c for r, c in config.starts]
    best = -np.inf
    seen = set()
    per_robot = []
    for r, c in config.starts:
        paths = set()
        for seq in itertools.product(range(8), repeat=config.budget):
            pos, cells = (r, c), []
            for a in seq:
                nr, nc = pos[0] + MOVES[a][0], pos[1] + MOVES[a][1]
                if 0 <= nr < config.height and 0 <= nc < config.width:
                    pos = (nr, nc)
                cells.append(pos[0] * config.width + pos[1])
            paths.add(frozenset(cells))
        per_robot.append(paths)
    for combo in itertools.product(*per_robot):
        visited = frozenset().union(*combo)
        if visited in seen:
            continue
        seen.add(visited)
        best = max(best, objective_of_cells(config, starts, visited))
    return best


@pytest.mark.parametrize("case", range(len(TINY)))
def test_bound_is_never_below_the_brute_force_optimum(case):
    config, _ = TINY[case]
    optimum = _best_by_brute_force(config)
    bound = upper_bound(config)
    assert bound >= optimum - 1e-9
    assert bound <= 20 * max(optimum, 1e-3)  # and it says something


@pytest.mark.parametrize("case", range(len(TINY)))
def test_bound_is_above_every_method(case):
    config, _ = TINY[case]
    bound = upper_bound(config)
    for method in ("rw", "sspg", "lawnmower"):
        rows = evaluate(config, method, episodes=3, seed=0)
        assert rows["objective"].max() <= bound + 1e-9


def test_bound_on_random_starts_holds_per_episode():
    config = EnvConfig(height=8, width=8, n_robots=3, budget=6)
    rows = evaluate(config, "sspg", episodes=4, seed=1)
    for _, team in rows.groupby("episode"):
        starts = [tuple(__import__("json").loads(p)[0]) for p in team.sort_values("robot")["path"]]
        assert team["objective"].iloc[0] <= upper_bound(config, starts) + 1e-9


def test_reachable_cells_are_within_the_budget():
    config = EnvConfig(height=9, width=9, n_robots=1, budget=2, starts=[(4, 4)])
    mask = reachable_cells(config, config.starts).reshape(9, 9)
    assert mask.sum() == 25 and mask[2:7, 2:7].all()


def test_bound_needs_start_cells():
    with pytest.raises(ValueError, match="starts: give the start cells"):
        upper_bound(EnvConfig(height=4, width=4, n_robots=1, budget=2))
    with pytest.raises(ValueError, match="distinct"):
        upper_bound(EnvConfig(height=4, width=4, n_robots=2, budget=2), [(0, 0), (0, 0)])


# ------------------------------------------------------------------------------ block bound
def _set_optimum(config, starts, k):
    """max g(X) = F(V_0 ∪ X) − F(V_0) over every set X of at most k reachable new cells, by direct
    log-determinants of the prior's blocks (no conditioning code), all sizes enumerated."""
    from suite.env import prior_of

    prior = prior_of(config)
    sigma, lam = prior.covariance(), prior.precision()
    s0 = [r * config.width + c for r, c in starts]
    free = np.flatnonzero(reachable_cells(config, starts))
    free = np.setdiff1d(free, s0)

    def f(sets):  # F(V_0 ∪ X) for a stack of sets X of one size
        cells = np.array([s0 + list(x) for x in sets])
        rows, cols = cells[:, :, None], cells[:, None, :]
        return 0.5 * (
            np.linalg.slogdet(sigma[rows, cols])[1] + np.linalg.slogdet(lam[rows, cols])[1]
        )

    base = float(f([()])[0])
    best, best_size = 0.0, 0
    for size in range(1, min(k, len(free)) + 1):
        top = float(f(list(itertools.combinations(free.tolist(), size))).max()) - base
        if top > best:
            best, best_size = top, size
    full = float(f([tuple(free.tolist())])[0]) - base if len(free) <= 16 else None
    return best, best_size, full


SET_WORLDS = [
    # (config, starts, block): the whole grid one block (exact), and partitions of it
    (EnvConfig(height=4, width=4, n_robots=2, budget=7), [(0, 0), (3, 2)], (4, 4)),
    (EnvConfig(height=4, width=4, n_robots=2, budget=7, lengthscale=1.6), [(1, 1), (2, 3)], (4, 4)),
    (EnvConfig(height=3, width=5, n_robots=1, budget=9, lengthscale=0.7), [(1, 2)], (3, 5)),
    (EnvConfig(height=4, width=5, n_robots=2, budget=8), [(0, 4), (3, 0)], (2, 3)),
    (EnvConfig(height=4, width=5, n_robots=2, budget=2, lengthscale=1.3), [(0, 0), (3, 4)], (2, 2)),
    (
        EnvConfig(height=5, width=4, n_robots=3, budget=6, lengthscale=0.8),
        [(0, 0), (2, 2), (4, 3)],
        (3, 3),
    ),
]


@pytest.mark.parametrize("case", range(len(SET_WORLDS)))
def test_block_bound_is_never_below_the_set_optimum_and_exact_on_one_block(case):
    """The block bound against the best *set* of at most K reachable cells, by brute force; on
    worlds whose K covers most of the grid, so the optimum sits where F is no longer monotone (more
    cells would lower it). With one block covering the grid the bound is that optimum itself."""
    from suite.bounds import block_bound

    config, starts, block = SET_WORLDS[case]
    k = config.n_robots * config.budget_moves
    optimum, size, full = _set_optimum(config, starts, k)
    bound = block_bound(config, starts, block)
    assert bound >= optimum - 1e-9
    if block == (config.height, config.width):
        assert bound == pytest.approx(optimum, abs=1e-6)
    if case < 3:  # the non-monotone part is reached: the optimum holds fewer cells than allowed
        assert size < min(k, config.n_cells - config.n_robots) and full < optimum
    greedy = upper_bound(config, starts, block=None)
    assert upper_bound(config, starts, block=block) == pytest.approx(min(greedy, bound))


def test_block_bound_is_tighter_than_the_greedy_prefix_bound_on_the_fig4_world():
    from suite.bounds import block_bound, greedy_prefix_bound
    from suite.env.rules import draw_starts

    config = EnvConfig(height=19, width=19, n_robots=7, budget_pct=40.0, starts="fixed")
    starts = [divmod(int(c), 19) for c in draw_starts(config, np.random.default_rng(0))]
    old, new = greedy_prefix_bound(config, starts), block_bound(config, starts)
    assert new < 0.85 * old  # measured: 239 → 188 nats
    assert upper_bound(config, starts) == new
    sspg = evaluate(config.replace(starts=starts), "sspg", episodes=1, seed=0)["objective"].iloc[0]
    assert sspg <= new


def test_subadditivity_over_disjoint_sets_by_direct_log_determinants():
    """The step the block bound rests on: g(X_1 ∪ X_2) ≤ g(X_1) + g(X_2) for disjoint sets, monotone
    or not, on random worlds and random sets (large ones included)."""
    rng = np.random.default_rng(7)
    for _ in range(200):
        h, w = (int(x) for x in rng.integers(3, 7, size=2))
        config = EnvConfig(
            height=h, width=w, n_robots=1, budget=1, lengthscale=float(rng.uniform(0.5, 1.8))
        )
        cells = rng.permutation(h * w)
        n0, n1, n2 = (int(x) for x in rng.integers(1, max(2, h * w // 3), size=3))
        s0, x1, x2 = (
            cells[:n0].tolist(),
            cells[n0 : n0 + n1].tolist(),
            cells[n0 + n1 : n0 + n1 + n2].tolist(),
        )
        union = objective_of_cells(config, s0, x1 + x2)
        parts = objective_of_cells(config, s0, x1) + objective_of_cells(config, s0, x2)
        assert union <= parts + 1e-9


def test_block_bound_rejects_bad_blocks_and_offsets():
    from suite.bounds import block_bound

    config = EnvConfig(height=6, width=6, n_robots=1, budget=3, starts=[(0, 0)])
    with pytest.raises(ValueError, match="at most 16 cells are enumerated exactly, got 5×4"):
        block_bound(config, block=(5, 4))
    with pytest.raises(ValueError, match="block must be two integers ≥ 1"):
        block_bound(config, block=(0, 2))
    with pytest.raises(ValueError, match=r"offsets must lie in \[0, 3\) × \[0, 4\)"):
        block_bound(config, offsets=[(3, 0)])
