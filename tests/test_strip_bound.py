"""The strip bound (suite/strip_bound.py): its window values against direct log-determinants, its
dynamic program against enumeration where the chain rule it uses is exact, the dead-end lemma on
random walks, and the bound never below the enumerated optimum on random tiny worlds."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from test_exact import _cells, _direct, _enumerate, _tiny_world

from suite.bounds import reachable_cells
from suite.env import EnvConfig
from suite.env.config import MOVES
from suite.strip_bound import _subset_values, strip_bound

#: random tiny worlds of the enumeration test (up to 4×4, 2 robots, 3 moves)
N_WORLDS = 40


def test_window_values_equal_direct_log_determinants():
    rng = np.random.default_rng(3)
    for c in (1, 2, 5, 8, 10):
        a = rng.normal(size=(c, c + 2))
        sig = a @ a.T + 0.1 * np.eye(c)
        lam = np.linalg.inv(sig)
        valid = rng.random(c) > 0.2
        out = _subset_values(sig, lam, valid)
        for mask in range(1 << c):
            ys = [i for i in range(c) if mask >> i & 1]
            if any(not valid[i] for i in ys):
                assert np.isnan(out[mask])
                continue
            ref = 0.0
            if ys:
                ref = 0.5 * (
                    np.linalg.slogdet(sig[np.ix_(ys, ys)])[1]
                    + np.linalg.slogdet(lam[np.ix_(ys, ys)])[1]
                )
            assert out[mask] == pytest.approx(ref, abs=1e-9)


@pytest.mark.parametrize("seed", range(6))
def test_dynamic_program_is_exact_where_the_chain_rule_is(seed):
    """On a grid of at most 3 columns and one strip of every row, the two-columns-back chain rule is
    exact, so with μ = 0 the bound is the best set of at most K reachable cells (every subset
    enumerated with direct log-determinants): no looser, and not below it."""
    rng = np.random.default_rng(seed)
    h, w = int(rng.integers(2, 6)), int(rng.integers(1, 4))
    config = EnvConfig(
        height=h, width=w, n_robots=1, budget=int(rng.integers(1, 4)),
        lengthscale=float(rng.uniform(0.5, 2.0)), nugget=1e-4,
    )  # fmt: skip
    start = divmod(int(rng.integers(h * w)), w)
    free = reachable_cells(config, [start])
    free[start[0] * w + start[1]] = False
    cells = np.flatnonzero(free)
    best = 0.0
    for k in range(1, min(config.budget_moves, len(cells)) + 1):
        for ys in itertools.combinations(cells, k):
            best = max(best, _direct(config, [start], frozenset(ys) | {start[0] * w + start[1]}))
    found = strip_bound(config, [start], height=5, mu_steps=0, orientations=(False,), offsets=(0,))
    assert found == pytest.approx(best, abs=1e-6)


def _low_cells(config: EnvConfig, starts, visited: frozenset[int]) -> int:
    """New cells with at most one 8-neighbour in the visited set (starts included)."""
    start_cells = {r * config.width + c for r, c in starts}
    low = 0
    for v in visited - start_cells:
        r, c = divmod(v, config.width)
        near = sum(
            (r + dr) * config.width + c + dc in visited
            for dr, dc in itertools.product((-1, 0, 1), repeat=2)
            if (dr, dc) != (0, 0) and 0 <= r + dr < config.height and 0 <= c + dc < config.width
        )
        low += near <= 1
    return low


def test_dead_end_lemma_holds_on_random_walks_and_fails_on_scattered_cells():
    """|X| + L(X) ≤ K + n for every team of walks; a scattered set breaks it (the check can fail)."""
    rng = np.random.default_rng(0)
    for _ in range(300):
        h, w, n = int(rng.integers(3, 9)), int(rng.integers(3, 9)), int(rng.integers(1, 4))
        moves = int(rng.integers(1, 12))
        config = EnvConfig(height=h, width=w, n_robots=n, budget=moves)
        cells = rng.choice(h * w, n, replace=False)
        starts = [divmod(int(c), w) for c in cells]
        plan = np.zeros((moves, n), dtype=np.int64)
        where = [list(s) for s in starts]
        for t in range(moves):
            for i in range(n):
                ok = [
                    a for a, (dr, dc) in enumerate(MOVES)
                    if 0 <= where[i][0] + dr < h and 0 <= where[i][1] + dc < w
                ]  # fmt: skip
                a = int(rng.choice(ok))
                plan[t, i] = a
                where[i][0] += MOVES[a][0]
                where[i][1] += MOVES[a][1]
        visited = _cells(config, starts, plan)
        new = len(visited) - n
        assert new + _low_cells(config, starts, visited) <= n * moves + n
    config = EnvConfig(height=7, width=7, n_robots=1, budget=4)
    scattered = frozenset({0, 2, 4, 6, 14, 16})  # start 0, then five isolated cells
    assert len(scattered) - 1 + _low_cells(config, [(0, 0)], scattered) > 4 + 1


@pytest.mark.parametrize("mu_steps", [0, 3])
def test_never_below_the_enumerated_optimum(mu_steps):
    rng = np.random.default_rng(11)
    gaps = []
    for _ in range(N_WORLDS):
        config, starts = _tiny_world(rng)
        best = _enumerate(config, starts)
        for height in (1, 2, 5):
            found = strip_bound(config, starts, height=height, mu_steps=mu_steps)
            assert found >= best - 1e-7, (config, starts, height, found, best)
            gaps.append(found - best)
    assert min(gaps) < 1e-6  # it is tight somewhere, not a bound that never comes near


def test_a_lowered_bound_is_caught():
    """The enumeration check can fail: the bound less 1 nat is below the optimum somewhere."""
    rng = np.random.default_rng(11)
    below = 0
    for _ in range(10):
        config, starts = _tiny_world(rng)
        below += strip_bound(config, starts) - 1.0 < _enumerate(config, starts) - 1e-7
    assert below > 0


def test_bad_inputs_are_refused():
    config = EnvConfig(height=4, width=4, n_robots=1, budget=2)
    with pytest.raises(ValueError, match="height must be an integer in \\[1, 5\\]"):
        strip_bound(config, [(0, 0)], height=6)
    with pytest.raises(ValueError, match="starts must be 1 distinct"):
        strip_bound(config, [(0, 0), (1, 1)])
    with pytest.raises(ValueError, match="mu_steps must be an integer ≥ 0"):
        strip_bound(config, [(0, 0)], mu_steps=-1)
    with pytest.raises(ValueError, match="offsets must lie in"):
        strip_bound(config, [(0, 0)], offsets=(7,))
