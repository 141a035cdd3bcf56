"""The exact solver (suite/exact.py) against the enumeration of every joint plan, with direct
log-determinants, on random tiny worlds; its node bounds against every completion beneath them;
its anytime bound; the methods under the optimum; the exact method and its study's check."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pandas as pd
import pytest

from suite.env import EnvConfig, InfoSamplingEnv
from suite.env.config import MOVES
from suite.env.env import prior_of
from suite.episodes import run_episode
from suite.exact import (
    TOL,
    _remaining,
    _root,
    _slot_bound,
    _walk_table,
    check_solvable,
    plan_value,
    solve,
)
from suite.gp.reference import mutual_information
from suite.methods import make

#: random tiny worlds of the enumeration test: up to 4×4, 2 robots, 3 moves
N_WORLDS = 60


def _tiny_world(rng: np.random.Generator) -> tuple[EnvConfig, list[tuple[int, int]]]:
    h, w = int(rng.integers(2, 5)), int(rng.integers(2, 5))
    n = int(rng.integers(1, 3))
    moves = int(rng.integers(1, 4))
    config = EnvConfig(
        height=h,
        width=w,
        n_robots=n,
        budget=moves,
        lengthscale=float(rng.uniform(0.5, 2.0)),
        nugget=float(rng.choice([1e-6, 1e-4, 1e-2])),
        variance=float(rng.uniform(0.5, 2.0)),
    )
    cells = rng.choice(h * w, n, replace=False)
    return config, [divmod(int(c), w) for c in cells]


def _walks(config: EnvConfig, start: tuple[int, int], moves: int) -> list[tuple[int, ...]]:
    """Every sequence of ``moves`` admissible moves from ``start``."""
    out: list[tuple[int, ...]] = []

    def grow(pos: tuple[int, int], acts: tuple[int, ...]) -> None:
        if len(acts) == moves:
            out.append(acts)
            return
        for a, (dr, dc) in enumerate(MOVES):
            r, c = pos[0] + dr, pos[1] + dc
            if 0 <= r < config.height and 0 <= c < config.width:
                grow((r, c), (*acts, a))

    grow(start, ())
    return out


def _direct(config: EnvConfig, starts, visited: frozenset[int]) -> float:
    """F(V) − F(V_0) by direct log-determinants (suite.gp.reference)."""
    sigma = prior_of(config).covariance()
    start_cells = [r * config.width + c for r, c in starts]
    return mutual_information(sigma, sorted(visited)) - mutual_information(sigma, start_cells)


def _cells(config: EnvConfig, starts, plan: np.ndarray) -> frozenset[int]:
    where = [list(s) for s in starts]
    out = {r * config.width + c for r, c in starts}
    for t in range(plan.shape[0]):
        for i in range(plan.shape[1]):
            where[i][0] += MOVES[int(plan[t, i])][0]
            where[i][1] += MOVES[int(plan[t, i])][1]
            out.add(where[i][0] * config.width + where[i][1])
    return frozenset(out)


def _enumerate(config: EnvConfig, starts, prefix: tuple[int, ...] = ()) -> float:
    """The best objective over every joint plan whose first decisions are ``prefix`` (decision
    order: timestep-major, robot-minor), each plan's cells scored by direct log-determinants."""
    n, moves = config.n_robots, config.budget_moves
    walks = [_walks(config, s, moves) for s in starts]
    scores: dict[frozenset[int], float] = {}
    best = -math.inf
    for combo in itertools.product(*walks):
        plan = np.array(combo, dtype=np.int64).T.reshape(moves, n)
        if tuple(plan.reshape(-1)[: len(prefix)]) != prefix:
            continue
        cells = _cells(config, starts, plan)
        if cells not in scores:
            scores[cells] = _direct(config, starts, cells)
        best = max(best, scores[cells])
    return best


def test_equals_enumeration_on_random_tiny_worlds():
    rng = np.random.default_rng(2026)
    checked = 0
    for _ in range(N_WORLDS):
        config, starts = _tiny_world(rng)
        found = solve(config, starts)
        assert found.proven
        truth = _enumerate(config, starts)
        assert found.value == pytest.approx(truth, abs=1e-9), (config, starts)
        # its plan is admissible and scores what it says, by the direct formula too
        assert _direct(config, starts, _cells(config, starts, found.plan)) == pytest.approx(
            found.value, abs=1e-9
        )
        assert found.bound >= truth - 1e-12 and found.gap <= 2 * TOL
        checked += 1
    assert checked == N_WORLDS


def _node_bound(config: EnvConfig, starts, prefix: tuple[int, ...], own: bool) -> float:
    """The solver's bound of the node after ``prefix``: its own (from its gains, ``own``) or the
    one its parent gives it (from the parent's gains, the cell it moved to left out), by the
    compiled pieces the search calls."""
    cells, sig, lamm, nb, rows, cols, start_idx, w0, lw0, s, lam = _root(config, starts)
    n, moves = config.n_robots, config.budget_moves
    m = len(cells)
    pos = start_idx.copy()
    visited = np.zeros(m, dtype=np.bool_)
    visited[start_idx] = True
    w, lw = list(w0), list(lw0)
    value = 0.0
    steps = prefix if own else prefix[:-1]

    def place(robot: int, a: int) -> None:
        nonlocal value, s, lam
        q = nb[pos[robot], a]
        assert q >= 0
        pos[robot] = q
        if visited[q]:
            return
        value += 0.5 * math.log(s[q] * lam[q])
        x = (sig[q] - sum(r[q] * r for r in w)) / math.sqrt(s[q])
        y = (lamm[q] - sum(r[q] * r for r in lw)) / math.sqrt(lam[q])
        s, lam = s - x**2, lam - y**2
        s[q] = lam[q] = 0.0
        w.append(x)
        lw.append(y)
        visited[q] = True

    for d, a in enumerate(steps):
        place(d % n, a)
    e = len(steps)
    left = np.zeros(n, dtype=np.int64)
    _remaining(e, n, moves, left)
    reach = int(left.max())
    level = 0
    active = np.arange(m, dtype=np.int64)[None, :]
    dp = np.zeros((moves + 9, m))
    if reach >= 2:
        _walk_table(
            level, sig, lamm, nb, s[None], lam[None], active, np.array([m]), visited,
            np.array(w), np.array(lw), len(w), reach, np.zeros(m, dtype=np.int64), dp,
        )  # fmt: skip
    else:
        dp[:] = 1e300
    gains = np.array(
        [0.5 * math.log(s[v] * lam[v]) if not visited[v] and s[v] * lam[v] > 1 else -1.0
         for v in range(m)]
    )  # fmt: skip
    keep = np.flatnonzero(gains > 0)
    order = keep[np.argsort(-gains[keep], kind="stable")]
    skip = -1
    tmp = pos.copy()
    if not own:  # the parent's gains, with the robot moved and its cell left out
        robot = (len(prefix) - 1) % n
        q = nb[pos[robot], prefix[-1]]
        tmp[robot] = q
        if not visited[q]:
            skip = q
            value += 0.5 * math.log(s[q] * lam[q])
        _remaining(len(prefix), n, moves, left)
    walk = np.array([dp[left[j], tmp[j]] for j in range(n)])
    used = np.zeros(m, dtype=np.bool_)
    return value + _slot_bound(
        gains[order], order.astype(np.int64), len(order), skip, rows, cols, tmp, left, used, walk
    )


@pytest.mark.parametrize("own", [True, False], ids=["own gains", "parent's gains"])
def test_node_bound_never_below_a_completion(own):
    rng = np.random.default_rng(7)
    nodes = 0
    for _ in range(25):
        config, starts = _tiny_world(rng)
        total = config.n_robots * config.budget_moves
        plan = solve(config, starts).plan.reshape(-1)
        for depth in range(1 if not own else 0, total):
            # the optimum's own prefix, and a random admissible one
            for prefix in (
                tuple(int(a) for a in plan[:depth]),
                _random_prefix(config, starts, depth, rng),
            ):
                bound = _node_bound(config, starts, prefix, own)
                assert bound >= _enumerate(config, starts, prefix) - 1e-9, (config, prefix)
                nodes += 1
    assert nodes > 100


def _random_prefix(config, starts, depth, rng) -> tuple[int, ...]:
    n = config.n_robots
    where = [list(s) for s in starts]
    out = []
    for d in range(depth):
        i = d % n
        ok = [
            a
            for a, (dr, dc) in enumerate(MOVES)
            if 0 <= where[i][0] + dr < config.height and 0 <= where[i][1] + dc < config.width
        ]
        a = int(rng.choice(ok))
        where[i][0] += MOVES[a][0]
        where[i][1] += MOVES[a][1]
        out.append(a)
    return tuple(out)


def test_a_bound_that_cannot_cut_is_caught():
    """The node-bound check fails on a bound that is too low (the bound less 1 nat)."""
    config = EnvConfig(height=3, width=3, n_robots=1, budget=2)
    starts = [(1, 1)]
    prefix = ()
    assert _node_bound(config, starts, prefix, True) - 1.0 < _enumerate(config, starts, prefix)


def test_stopped_search_gives_a_certified_anytime_bound():
    config = EnvConfig(height=5, width=5, n_robots=2, budget=4)
    starts = [(0, 0), (4, 3)]
    full = solve(config, starts)
    assert full.proven
    for limit in (1, 10, 100):
        part = solve(config, starts, node_limit=limit)
        assert not part.proven and part.nodes <= limit + 1
        assert part.bound >= full.value - 1e-12
        assert part.value <= full.value + 1e-12
    # an incumbent that is already optimal: nothing beats it, and it is proven
    again = solve(config, starts, incumbent=full.plan)
    assert again.proven and again.value == pytest.approx(full.value, abs=1e-12)
    assert again.nodes <= full.nodes


@pytest.mark.parametrize("method", ["rw", "lawnmower", "sspg", "rollout", "search"])
def test_no_method_scores_above_the_optimum(method):
    rng = np.random.default_rng(11)
    for episode in range(6):
        config, starts = _tiny_world(rng)
        world = config.replace(starts=[list(s) for s in starts])
        env = InfoSamplingEnv(world)
        played = run_episode(env, make(method, world), episode)
        assert played["objective"] <= solve(config, starts).value + 1e-9


def test_exact_method_plays_the_optimum_through_the_env():
    config = EnvConfig(height=5, width=5, n_robots=2, budget=3)
    env = InfoSamplingEnv(config)
    method = make("exact", config)
    for seed in range(3):
        played = run_episode(env, method, seed)
        proof = method.proofs[-1]
        assert proof.proven
        assert played["objective"] == pytest.approx(proof.value, abs=1e-9)
        starts = [tuple(p[0]) for p in played["paths"]]
        assert proof.value >= proof.incumbent - 1e-12  # never below the rollout's plan
        assert plan_value(config, starts, proof.plan) == pytest.approx(proof.value, abs=1e-9)


def test_bad_inputs_are_refused_before_any_work():
    config = EnvConfig(height=4, width=4, n_robots=2, budget=2)
    with pytest.raises(ValueError, match="starts must be 2 distinct"):
        solve(config, [(0, 0), (0, 0)])
    with pytest.raises(ValueError, match="off the 4×4 grid"):
        solve(config, [(0, 0), (4, 1)])
    with pytest.raises(ValueError, match="node_limit must be a positive"):
        solve(config, [(0, 0), (1, 1)], node_limit=0)
    with pytest.raises(ValueError, match="time_limit must be a positive"):
        solve(config, [(0, 0), (1, 1)], time_limit=-1)
    with pytest.raises(ValueError, match="plan must have shape"):
        solve(config, [(0, 0), (1, 1)], incumbent=np.zeros((3, 2), dtype=int))
    with pytest.raises(ValueError, match="leaves the grid"):
        solve(config, [(0, 0), (1, 1)], incumbent=np.zeros((2, 2), dtype=int))
    big = EnvConfig(height=19, width=19, n_robots=10, budget=14)
    with pytest.raises(ValueError, match="140 decisions; at most 64"):
        check_solvable(big, [(i, i) for i in range(10)])
    with pytest.raises(ValueError, match="time_limit must be a positive"):
        make("exact", config, time_limit=0)


# ------------------------------------------------------------------ the optimality check
def _rows(ratios: dict[str, list[float]], proven: bool = True) -> pd.DataFrame:
    """Synthetic rows of one world: the optimum 10 nats on each of 3 seeds × 4 episodes, and
    each method at its ratio of it."""
    out = []
    for method, values in {"exact": [1.0], **ratios}.items():
        for seed in range(3):
            for episode in range(4):
                ratio = values[(seed * 4 + episode) % len(values)]
                out.append(
                    {
                        "method": method,
                        "obs_mode": "paper",
                        "height": 5,
                        "width": 5,
                        "n_robots": 2,
                        "budget_moves": 5,
                        "seed": seed,
                        "episode": episode,
                        "robot": 0,
                        "objective": 10.0 * ratio,
                        "upper_bound": 11.0 if method == "exact" else np.nan,
                        "proven": proven if method == "exact" else np.nan,
                    }
                )
    return pd.DataFrame(out)


def _verdicts(rows: pd.DataFrame) -> dict[str, str]:
    from suite.study.checks.optimality import claims

    return {c["claim"]: c["verdict"] for c in claims(rows)}


def test_optimality_claims_both_ways():
    good = _verdicts(_rows({"sspg": [0.9, 0.92, 0.88], "rollout": [0.99, 0.98, 1.0]}))
    world = "5×5, 2 robots × 5 moves"
    assert (
        good["[beyond the paper] The optimum is proven on every episode of every world"]
        == "confirmed"
    )
    assert good["[beyond the paper] No method's episode scores above the optimum"] == "confirmed"
    assert (
        good[f"[beyond the paper] SSPG reaches 1 − 1/e of the optimum on every episode ({world})"]
        == "confirmed"
    )  # noqa: E501
    assert (
        good[f"[beyond the paper] Rollout is within 5% of the optimum on average ({world})"]
        == "confirmed"
    )  # noqa: E501
    # the bound at 1.1× the optimum exactly: its share 1/1.1 has no spread, no interval
    bad = _verdicts(
        _rows({"sspg": [0.9, 0.5, 0.9], "rollout": [0.9, 0.91, 0.89], "rw": [1.01]}, proven=False)
    )
    assert (
        bad["[beyond the paper] The optimum is proven on every episode of every world"] == "refuted"
    )
    assert bad["[beyond the paper] No method's episode scores above the optimum"] == "refuted"
    assert (
        bad[f"[beyond the paper] SSPG reaches 1 − 1/e of the optimum on every episode ({world})"]
        == "refuted"
    )  # noqa: E501
    assert (
        bad[f"[beyond the paper] Rollout is within 5% of the optimum on average ({world})"]
        == "refuted"
    )  # noqa: E501


def test_optimality_bound_claim_both_ways():
    from suite.study.checks.optimality import claims

    rows = _rows({"sspg": [0.9]})
    loose = rows.assign(upper_bound=np.where(rows["method"] == "exact", 13.0, np.nan))
    loose.loc[(loose["method"] == "exact") & (loose["seed"] == 1), "upper_bound"] = 12.5
    tight = rows.assign(upper_bound=np.where(rows["method"] == "exact", 10.3, np.nan))
    tight.loc[(tight["method"] == "exact") & (tight["seed"] == 1), "upper_bound"] = 10.2

    def bound_verdict(frame):
        return next(
            c["verdict"]
            for c in claims(frame)
            if "block bound" in c["claim"] and "within" in c["claim"] and "every" not in c["claim"]
        )

    assert bound_verdict(loose) == "refuted"
    assert bound_verdict(tight) == "confirmed"
