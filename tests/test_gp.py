"""The numerical core against the textbook formulas (direct log-determinants)."""

import numpy as np
import pytest

from suite.env import MOVES, EnvConfig, InfoSamplingEnv
from suite.gp import ConditioningError, GridPrior, InformationState, compiled, mutual_information
from suite.gp import reference as ref

N_CASES = 240
TOL = 1e-8


def _random_case(seed: int) -> tuple[EnvConfig, np.random.Generator]:
    rng = np.random.default_rng(seed)
    height, width = (int(x) for x in rng.integers(3, 13, size=2))
    n_robots = int(rng.integers(1, min(6, height * width) + 1))
    config = EnvConfig(
        height=height,
        width=width,
        n_robots=n_robots,
        budget=int(rng.integers(2, 6)),
        lengthscale=float(rng.uniform(0.5, 2.0)),
        nugget=float(10 ** rng.uniform(-8, -4)),
        reward=("mi_gain", "eq4", "diag")[seed % 3],
    )
    return config, rng


def _simulate(config: EnvConfig, starts, moves):
    """Reference world: index-order moves, off-grid stays, rewards by direct log-determinants."""
    sigma = GridPrior(
        config.height, config.width, config.lengthscale, 1.0, config.nugget
    ).covariance()
    pos = [list(s) for s in starts]
    visited = {r * config.width + c for r, c in pos}
    rewards = []
    for step in moves:
        row_rewards = []
        for i, a in enumerate(step):
            r, c = pos[i][0] + MOVES[a][0], pos[i][1] + MOVES[a][1]
            if not (0 <= r < config.height and 0 <= c < config.width):
                row_rewards.append(0.0)
                continue
            pos[i] = [r, c]
            cell = r * config.width + c
            # the reward mode's formula, in extended precision where Σ is ill-conditioned
            extended = config.reward != "diag"
            row_rewards.append(ref.reward(sigma, visited, cell, config.reward, extended=extended))
            visited.add(cell)
        rewards.append(row_rewards)
    return np.array(rewards), visited, sigma


@pytest.mark.parametrize("seed", range(N_CASES))
def test_rewards_match_direct_log_determinants(seed):
    config, rng = _random_case(seed)
    env = InfoSamplingEnv(config)
    env.reset(seed=seed)
    starts = env.start_cells
    moves = []
    got = []
    while env.agents:
        # random moves: off-grid ones, revisits and shared cells all occur on these small grids
        step = [int(a) for a in rng.integers(0, 8, size=config.n_robots)]
        moves.append(step)
        _, rewards, _, _, _ = env.step(dict(zip(env.agents, step)))
        got.append([rewards[f"robot_{i}"] for i in range(config.n_robots)])
    want, visited, sigma = _simulate(config, starts, moves)
    np.testing.assert_allclose(np.array(got), want, rtol=0, atol=TOL)
    start_cells = [r * config.width + c for r, c in starts]
    objective = ref.mutual_information(sigma, visited, True) - ref.mutual_information(
        sigma, start_cells, True
    )
    assert env.objective() == pytest.approx(objective, abs=TOL)
    if config.reward == "mi_gain":
        assert float(np.sum(got)) == pytest.approx(objective, abs=TOL)


def test_cases_cover_revisits_off_grid_moves_and_shared_cells():
    seen = {"off_grid": 0, "revisit": 0, "shared": 0}
    for seed in range(N_CASES):
        config, rng = _random_case(seed)
        env = InfoSamplingEnv(config)
        env.reset(seed=seed)
        while env.agents:
            step = [int(a) for a in rng.integers(0, 8, size=config.n_robots)]
            before = env.visited_mask().ravel().copy()
            on_grid = [env.on_grid(i)[a] for i, a in enumerate(step)]
            env.step(dict(zip(env.agents, step)))
            cells = [r * config.width + c for r, c in env.positions]
            seen["off_grid"] += on_grid.count(False)
            seen["revisit"] += sum(before[c] for c, ok in zip(cells, on_grid) if ok)
            seen["shared"] += len(cells) - len(set(cells))
    assert all(v > 50 for v in seen.values()), seen


@pytest.mark.parametrize("shape", [(1, 1), (1, 7), (4, 9), (12, 5)])
def test_prior_matches_definition(shape):
    height, width = shape
    prior = GridPrior(height, width, lengthscale=1.3, variance=2.0, nugget=1e-5)
    rows, cols = np.divmod(np.arange(height * width), width)
    d2 = (rows[:, None] - rows[None]) ** 2 + (cols[:, None] - cols[None]) ** 2
    sigma = 2.0 * (np.exp(-d2 / (2 * 1.3**2)) + 1e-5 * np.eye(height * width))
    np.testing.assert_allclose(prior.covariance(), sigma, rtol=1e-14, atol=1e-15)
    inverse = np.linalg.inv(sigma)
    np.testing.assert_allclose(
        prior.precision(), inverse, rtol=1e-8, atol=1e-8 * np.abs(inverse).max()
    )
    np.testing.assert_allclose(prior.precision_diag, np.diag(inverse), rtol=1e-8)
    assert prior.log_det_covariance == pytest.approx(np.linalg.slogdet(sigma)[1], abs=1e-8)


def test_large_grid_columns_match_dense_formula():
    prior = GridPrior(40, 33, lengthscale=1.7, variance=1.0, nugget=1e-6)  # above the dense limit
    cells = np.array([0, 17, 700, 1319])
    rows, cols = np.divmod(np.arange(prior.n_cells), 33)
    r, c = np.divmod(cells, 33)
    d2 = (rows[:, None] - r[None]) ** 2 + (cols[:, None] - c[None]) ** 2
    want = np.exp(-d2 / (2 * 1.7**2))
    want[cells, np.arange(len(cells))] += 1e-6
    np.testing.assert_allclose(prior.covariance_columns(cells), want, rtol=1e-13, atol=1e-15)
    lam = prior.precision_columns(cells)
    # Σ Λ[:, cells] = I[:, cells], applied through the Kronecker structure
    maps = lam.T.reshape(len(cells), 40, 33)
    applied = prior.kernel_rows @ maps @ prior.kernel_cols.T + 1e-6 * maps
    eye = np.zeros_like(lam)
    eye[cells, np.arange(len(cells))] = 1.0
    np.testing.assert_allclose(applied.reshape(len(cells), -1).T, eye, atol=1e-8)


@pytest.mark.parametrize("seed", range(20))
def test_objective_from_scratch_matches_reference(seed):
    rng = np.random.default_rng(seed)
    h, w = (int(x) for x in rng.integers(2, 10, size=2))
    prior = GridPrior(h, w, float(rng.uniform(0.5, 2)), float(rng.uniform(0.5, 2)), 1e-6)
    cells = rng.choice(h * w, size=int(rng.integers(0, h * w + 1)), replace=False)
    want = ref.mutual_information(prior.covariance(), cells, extended=True)
    assert mutual_information(prior, cells) == pytest.approx(want, abs=TOL)


@pytest.mark.parametrize("seed", range(10))
def test_posterior_variance_and_rollback(seed):
    rng = np.random.default_rng(100 + seed)
    prior = GridPrior(7, 9, float(rng.uniform(0.5, 2)), 1.0, 1e-6)
    sigma = prior.covariance()
    state = InformationState(prior, "mi_gain", capacity=prior.n_cells)
    cells = [int(c) for c in rng.choice(prior.n_cells, size=25, replace=False)]
    state.reset(cells[:5])
    for cell in cells[5:15]:
        state.visit(cell)
    before = state.gains(np.arange(prior.n_cells))
    mark = state.checkpoint()
    for cell in cells[15:20]:
        state.visit(cell)
    state.rollback(mark)
    np.testing.assert_array_equal(state.gains(np.arange(prior.n_cells)), before)
    state.commit()
    v = np.array(cells[:15])
    u = np.setdiff1d(np.arange(prior.n_cells), v)
    post = sigma[np.ix_(u, u)] - sigma[np.ix_(u, v)] @ np.linalg.solve(
        sigma[np.ix_(v, v)], sigma[np.ix_(v, u)]
    )
    var = state.posterior_variance()
    np.testing.assert_allclose(var[u], np.diag(post), atol=1e-10)
    assert np.all(var[v] == 0.0)


def test_revisit_earns_exactly_zero_in_every_mode():
    for mode in ("mi_gain", "eq4", "diag"):
        prior = GridPrior(5, 5, 1.0, 1.0, 1e-6)
        state = InformationState(prior, mode, capacity=25)
        state.reset([0, 6])
        assert state.visit(12) > 0
        assert state.visit(12) == 0.0
        assert state.visit(0) == 0.0
        assert np.all(state.gains([0, 6, 12]) == 0.0)


def test_conditioning_failure_names_lengthscale_and_nugget():
    prior = GridPrior(12, 12, lengthscale=4.0, variance=1.0, nugget=1e-17)
    state = InformationState(prior, "mi_gain", capacity=prior.n_cells)
    with pytest.raises(ConditioningError, match=r"lengthscale=4\.0.*nugget=1e-17"):
        state.reset(range(prior.n_cells))


@pytest.mark.parametrize("seed", range(40))
def test_lookahead_gains_match_direct_log_determinants(seed):
    """``BatchedPlan`` (the rollout's E copies of one world, each timestep planned robot by robot
    from a pending block) against direct log-determinants: every candidate cell's reward given
    the world's own visits, revisits and cells taken earlier in the timestep included."""
    from suite.gp.batched import BatchedInformationState, BatchedPlan, PlanStart

    rng = np.random.default_rng(1000 + seed)
    height, width = (int(x) for x in rng.integers(3, 9, size=2))
    n_cells, n_robots, worlds = height * width, int(rng.integers(1, 5)), int(rng.integers(1, 6))
    n_robots = min(n_robots, n_cells)
    prior = GridPrior(
        height, width, float(rng.uniform(0.5, 1.5)), 1.0, float(10 ** -rng.uniform(4, 7))
    )
    reward = ("mi_gain", "eq4")[seed % 2]
    steps = int(rng.integers(1, 4))
    base = BatchedInformationState(prior, reward, 1, n_robots * (steps + 3))
    starts = rng.choice(n_cells, size=n_robots, replace=False)
    base.reset(starts[None])
    # one committed timestep on the base, so the copies start from a non-trivial factor
    first = rng.integers(0, n_cells, size=n_robots)
    base.visit(first[None], np.ones((1, n_robots), dtype=bool))
    sigma = prior.covariance()
    visited = [set(starts.tolist()) | set(first.tolist()) for _ in range(worlds)]
    plan = BatchedPlan(PlanStart(base), worlds, n_robots * steps)
    for _ in range(steps):
        plan.begin_timestep(n_robots)
        for _ in range(n_robots):
            # candidates: visited cells, fresh cells and off-grid entries, 4 per world
            cells = rng.integers(0, n_cells, size=(worlds, 4))
            on_grid = rng.random((worlds, 4)) > 0.15
            gains = plan.gains(cells, on_grid)
            for e in range(worlds):
                for m in range(4):
                    want = (
                        ref.reward(sigma, visited[e], cells[e, m], reward, extended=True)
                        if on_grid[e, m]
                        else 0.0
                    )
                    assert gains[e, m] == pytest.approx(want, abs=TOL)
            pick = rng.integers(0, 4, size=worlds)
            got = plan.place(pick)
            np.testing.assert_array_equal(got, gains[np.arange(worlds), pick])
            for e in range(worlds):
                if on_grid[e, pick[e]]:
                    visited[e].add(int(cells[e, pick[e]]))
        plan.end_timestep()


def test_condition_number_is_the_dense_covariances_on_many_random_priors():
    from suite.gp.prior import GridPrior

    rng = np.random.default_rng(7)
    for _ in range(30):
        h, w = (int(x) for x in rng.integers(2, 14, 2))
        ell, nugget = float(rng.uniform(0.3, 1.5)), float(10 ** rng.uniform(-6, -1))
        prior = GridPrior(h, w, ell, float(rng.uniform(0.5, 2.0)), nugget)
        want = np.linalg.cond(prior.covariance())
        assert prior.condition_number == pytest.approx(want, rel=1e-6 if want < 1e8 else 1e-3)


# ------------------------------------------------------------ compiled kernels against numpy
def _random_batch(rng, smallest_side, most_worlds):
    """A random prior (sides smallest_side-8, lengthscale 0.4-2, nugget 1e-7-1e-3), a robot
    count (1-4, at most the cells) and a world count (1 to most_worlds - 1)."""
    height, width = (int(x) for x in rng.integers(smallest_side, 9, size=2))
    n_robots = int(rng.integers(1, min(5, height * width) + 1))
    count = int(rng.integers(1, most_worlds))
    prior = GridPrior(
        height, width, float(rng.uniform(0.4, 2.0)), 1.0, float(10 ** -rng.uniform(3, 7))
    )
    return prior, n_robots, count


@pytest.mark.skipif(not compiled.ENABLED, reason="numba is not installed or SUITE_COMPILED=0")
@pytest.mark.parametrize("seed", range(12))
def test_compiled_push_gives_the_numpy_paths_bits(seed, monkeypatch):
    """``BatchedConditioner.push`` through ``suite.gp.compiled`` and through numpy, from the
    same worlds: the same bits in every row, diagonal, visited mask and returned value, over
    whole episodes with revisits, off-grid moves and cells shared within a timestep."""
    from suite.gp.batched import BatchedInformationState

    rng = np.random.default_rng(500 + seed)
    prior, n_robots, worlds = _random_batch(rng, 2, 6)
    n_cells = prior.n_cells
    reward = ("mi_gain", "eq4")[seed % 2]
    steps = int(rng.integers(1, 6))
    starts = np.stack([rng.choice(n_cells, n_robots, replace=False) for _ in range(worlds)])
    moves = rng.integers(0, n_cells, size=(steps, worlds, n_robots))
    on_grid = rng.random((steps, worlds, n_robots)) > 0.2
    got = {}
    for enabled in (True, False):
        monkeypatch.setattr(compiled, "ENABLED", enabled)
        state = BatchedInformationState(prior, reward, worlds, n_robots * (steps + 1))
        state.reset(starts)
        rewards = [state.visit(moves[t], on_grid[t]) for t in range(steps)]
        cond = state.conditioner
        got[enabled] = (np.stack(rewards), cond._v[:, : cond.k].copy(), cond.diag.copy())
        got[enabled] += (cond.conditioned.copy(),)
    for a, b in zip(got[True], got[False]):
        np.testing.assert_array_equal(a, b)


@pytest.mark.skipif(not compiled.ENABLED, reason="numba is not installed or SUITE_COMPILED=0")
@pytest.mark.parametrize("seed", range(20))
def test_compiled_greedy_step_agrees_with_the_numpy_lookahead(seed, monkeypatch):
    """``BatchedPlan.greedy`` (deterministic SSPG's move, one compiled pass per world) against
    its numpy path (``gains``, the tie rule, ``place``) over whole planned episodes from several
    starting worlds: the same moves, the same rewards to 1e-12."""
    from suite.env.rules import move_table
    from suite.gp.batched import BatchedInformationState, BatchedPlan, PlanStart

    rng = np.random.default_rng(900 + seed)
    prior, n_robots, starts_n = _random_batch(rng, 3, 4)
    n_cells, height, width = prior.n_cells, prior.height, prior.width
    reward = ("mi_gain", "eq4")[seed % 2]
    steps = int(rng.integers(1, 5))
    base = BatchedInformationState(prior, reward, starts_n, n_robots * (steps + 2))
    base.reset(np.stack([rng.choice(n_cells, n_robots, replace=False) for _ in range(starts_n)]))
    base.visit(
        rng.integers(0, n_cells, size=(starts_n, n_robots)), np.ones((starts_n, n_robots), bool)
    )
    owner = rng.integers(0, starts_n, size=int(rng.integers(1, 7)))
    here0 = rng.integers(0, n_cells, size=(len(owner), n_robots))
    table = move_table(height, width)
    got = {}
    for enabled in (True, False):
        monkeypatch.setattr(compiled, "ENABLED", enabled)
        plan = BatchedPlan(
            PlanStart(base, np.arange(starts_n)), len(owner), n_robots * steps, owner
        )
        here, log = here0.copy(), []
        for _ in range(steps):
            plan.begin_timestep(n_robots)
            for j in range(n_robots):
                cells, rewards = plan.greedy(here[:, j], 1e-12, table)
                here[:, j] = cells
                log.append((cells.copy(), rewards.copy()))
            plan.end_timestep()
        got[enabled] = log
    for (cells_a, rew_a), (cells_b, rew_b) in zip(got[True], got[False]):
        np.testing.assert_array_equal(cells_a, cells_b)
        np.testing.assert_allclose(rew_a, rew_b, rtol=0, atol=1e-12)
