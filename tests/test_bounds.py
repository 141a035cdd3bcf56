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
