"""The world's rules (docs/DESIGN.md §1, §3) and the PettingZoo contract."""

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

from suite.env import MOVES, EnvConfig, InfoSamplingEnv, obs_modes
from suite.gp import reference as ref

SMALL = EnvConfig(height=6, width=5, n_robots=3, budget=6)


@pytest.mark.parametrize("obs_mode", obs_modes())
def test_parallel_api(obs_mode):
    parallel_api_test(InfoSamplingEnv(SMALL.replace(obs_mode=obs_mode)), num_cycles=100)


def _rollout(config, seed, action_seed=0):
    env = InfoSamplingEnv(config)
    obs, infos = env.reset(seed=seed)
    rng = np.random.default_rng(action_seed)
    trace = [(obs, infos)]
    while env.agents:
        actions = dict(zip(env.agents, rng.integers(0, 8, size=len(env.agents)).tolist()))
        trace.append(env.step(actions))
    return trace, env


@pytest.mark.parametrize("obs_mode", obs_modes())
def test_same_seed_same_episode_bit_for_bit(obs_mode):
    config = SMALL.replace(obs_mode=obs_mode)
    a, env_a = _rollout(config, seed=3)
    b, env_b = _rollout(config, seed=3)
    assert len(a) == len(b)
    for step_a, step_b in zip(a, b):
        for part_a, part_b in zip(step_a, step_b):
            for agent in part_a:
                va, vb = part_a[agent], part_b[agent]
                if isinstance(va, np.ndarray):
                    assert va.tobytes() == vb.tobytes()
                else:  # an info: the cell and the action mask
                    np.testing.assert_equal(va, vb)
    assert env_a.objective() == env_b.objective()
    c, _ = _rollout(config, seed=4)
    cells = [[info["cell"] for info in trace[0][1].values()] for trace in (a, c)]
    assert cells[0] != cells[1]  # another seed, other start cells


def test_budget_from_percentage():
    assert EnvConfig(height=19, width=19, n_robots=7, budget_pct=40).budget_moves == 21
    assert EnvConfig(height=19, width=19, n_robots=7).budget_moves == 21  # default 40%
    assert EnvConfig(height=19, width=19, n_robots=10, budget_pct=40).budget_moves == 14
    assert EnvConfig(height=3, width=3, n_robots=8, budget_pct=1).budget_moves == 1  # max(1, ·)
    assert EnvConfig(height=19, width=19, n_robots=7, budget=5).budget_moves == 5


def test_budget_end_is_a_termination():
    env = InfoSamplingEnv(SMALL)
    env.reset(seed=0)
    for t in range(SMALL.budget):
        assert env.agents == env.possible_agents
        _, _, terms, truncs, _ = env.step({a: 2 for a in env.agents})
        assert not any(truncs.values())
        assert all(terms.values()) == (t == SMALL.budget - 1)
        assert any(terms.values()) == (t == SMALL.budget - 1)
    assert env.agents == []
    with pytest.raises(ValueError, match="episode is over"):
        env.step({a: 0 for a in env.possible_agents})


def test_start_rules():
    cfg = SMALL.replace(starts="random")
    env = InfoSamplingEnv(cfg)
    starts = {tuple(env.reset(seed=s)[1]["robot_0"]["cell"]) for s in range(20)}
    assert len(starts) > 5
    fixed = InfoSamplingEnv(SMALL.replace(starts="fixed", start_seed=7))
    a = [fixed.reset(seed=s) and fixed.start_cells for s in range(5)]
    assert all(x == a[0] for x in a)
    cells = np.random.default_rng(7).choice(30, size=3, replace=False)
    assert a[0] == [divmod(int(c), 5) for c in cells]
    other = InfoSamplingEnv(SMALL.replace(starts="fixed", start_seed=8))
    other.reset(seed=0)
    assert other.start_cells != a[0]
    explicit = InfoSamplingEnv(SMALL.replace(starts=[(0, 0), (5, 4), (2, 2)]))
    _, infos = explicit.reset(seed=1)
    assert [infos[f"robot_{i}"]["cell"] for i in range(3)] == [(0, 0), (5, 4), (2, 2)]


def test_start_cells_are_visited_and_earn_nothing():
    env = InfoSamplingEnv(SMALL.replace(starts=[(2, 2), (2, 3), (4, 0)]))
    env.reset(seed=0)
    mask = env.visited_mask()
    assert mask[2, 2] and mask[2, 3] and mask[4, 0] and mask.sum() == 3
    # robot 0 moves E onto robot 1's start cell, robot 1 moves W onto robot 0's: both revisits
    _, rewards, _, _, infos = env.step({"robot_0": 2, "robot_1": 6, "robot_2": 0})
    assert rewards["robot_0"] == 0.0 and rewards["robot_1"] == 0.0
    assert rewards["robot_2"] > 0
    assert infos["robot_0"]["cell"] == (2, 3) and infos["robot_1"]["cell"] == (2, 2)


def test_off_grid_move_stays_earns_zero_and_spends_budget():
    env = InfoSamplingEnv(SMALL.replace(starts=[(0, 0), (5, 4), (3, 2)]))
    env.reset(seed=0)
    for action in (0, 1, 7, 6, 5):  # N, NE, NW, W, SW all leave the grid from (0, 0)
        _, rewards, _, _, infos = env.step({"robot_0": action, "robot_1": 3, "robot_2": 4})
        assert infos["robot_0"]["cell"] == (0, 0)
        assert rewards["robot_0"] == 0.0
    assert env.timestep == 5
    assert env.paths[0] == [(0, 0)] * 6


def test_robots_move_in_index_order_and_may_share_a_cell():
    env = InfoSamplingEnv(SMALL.replace(starts=[(2, 1), (2, 3), (0, 0)]))
    env.reset(seed=0)
    sigma = env.prior_covariance()
    visited = {2 * 5 + 1, 2 * 5 + 3, 0}
    _, rewards, _, _, infos = env.step({"robot_0": 2, "robot_1": 6, "robot_2": 3})
    assert infos["robot_0"]["cell"] == infos["robot_1"]["cell"] == (2, 2)
    want = ref.reward(sigma, visited, 12, "mi_gain")
    assert rewards["robot_0"] == pytest.approx(want, abs=1e-8)
    assert rewards["robot_1"] == 0.0  # robot 0 got there first in the same timestep
    want2 = ref.reward(sigma, visited | {12}, 6, "mi_gain")
    assert rewards["robot_2"] == pytest.approx(want2, abs=1e-8)


def test_action_order_is_n_ne_e_se_s_sw_w_nw():
    assert MOVES == ((-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1))
    for action, (dr, dc) in enumerate(MOVES):
        env = InfoSamplingEnv(EnvConfig(height=5, width=5, n_robots=1, budget=1, starts=[(2, 2)]))
        env.reset(seed=0)
        _, _, _, _, infos = env.step({"robot_0": action})
        assert infos["robot_0"]["cell"] == (2 + dr, 2 + dc)


def test_observations():
    k = 1
    cfg = SMALL.replace(starts=[(0, 0), (5, 4), (3, 2)], patch_radius=k)
    env = InfoSamplingEnv(cfg.replace(obs_mode="paper"))
    obs, _ = env.reset(seed=0)
    np.testing.assert_allclose(obs["robot_1"], [1.0, 1.0, 1.0])
    np.testing.assert_allclose(obs["robot_2"], [3 / 5, 2 / 4, 1.0])
    obs, *_ = env.step({"robot_0": 4, "robot_1": 0, "robot_2": 0})
    np.testing.assert_allclose(obs["robot_0"], [1 / 5, 0.0, 5 / 6], rtol=1e-6)

    env = InfoSamplingEnv(cfg.replace(obs_mode="local"))
    obs, _ = env.reset(seed=0)
    o = obs["robot_0"]
    assert o.shape == (3 + 2 * 9,)
    std = env.posterior_std() / np.sqrt(1 + cfg.nugget)
    patch = o[3:12].reshape(3, 3)
    visited = o[12:].reshape(3, 3)
    assert np.all(patch[0] == 0) and np.all(patch[:, 0] == 0)  # off the grid: padded with 0
    assert patch[1, 1] == 0.0 and visited[1, 1] == 1.0  # own (visited) cell
    np.testing.assert_allclose(patch[1:, 1:], std[:2, :2], rtol=1e-6)
    assert env.observation_space("robot_0").contains(o)

    env = InfoSamplingEnv(cfg.replace(obs_mode="global"))
    obs, _ = env.reset(seed=0)
    np.testing.assert_allclose(
        obs["robot_2"][3:], (env.posterior_std() / np.sqrt(1 + cfg.nugget)).ravel(), rtol=1e-6
    )


def test_posterior_variance_and_visited_set_exposed():
    trace, env = _rollout(SMALL, seed=1)
    var = env.posterior_variance()
    mask = env.visited_mask()
    assert var.shape == (6, 5) and mask.shape == (6, 5)
    assert np.all(var[mask] == 0.0) and np.all(var[~mask] > 0)
    assert set(env.visited_cells) == {tuple(x) for x in np.argwhere(mask)}
    assert len(env.paths[0]) == SMALL.budget + 1


def test_lookahead_leaves_the_state_unchanged():
    env = InfoSamplingEnv(SMALL)
    env.reset(seed=2)
    env.step({a: 3 for a in env.agents})
    before = (env.posterior_variance().copy(), env.visited_mask().copy(), env.positions.copy())
    with env.lookahead() as plan:
        gains0 = plan.gains(0)
        plan.place(0, int(np.argmax(gains0)))
        plan.gains(1)
        with pytest.raises(ValueError, match="index order"):
            plan.gains(0)
    after = (env.posterior_variance(), env.visited_mask(), env.positions)
    for x, y in zip(before, after):
        np.testing.assert_array_equal(x, y)
    with env.lookahead() as plan:
        np.testing.assert_array_equal(plan.gains(0), gains0)


def test_planner_gains_equal_step_rewards():
    env = InfoSamplingEnv(SMALL)
    env.reset(seed=5)
    actions, planned = {}, {}
    with env.lookahead() as plan:
        for i, agent in enumerate(env.agents):
            a = int(np.argmax(plan.gains(i)))
            planned[agent] = plan.place(i, a)
            actions[agent] = a
    _, rewards, *_ = env.step(actions)
    assert rewards == pytest.approx(planned, abs=1e-12)


@pytest.mark.parametrize(
    "config",
    [
        EnvConfig(height=6, width=5, n_robots=3, budget=6),
        EnvConfig(height=7, width=7, n_robots=4, budget=5, obs_mode="local", reward="eq4"),
        EnvConfig(
            height=5, width=8, n_robots=2, budget=9, obs_mode="global", lengthscale=2.0, nugget=1e-8
        ),
        EnvConfig(height=3, width=3, n_robots=5, budget=7, starts="fixed"),
        EnvConfig(height=12, width=12, n_robots=6, budget=9, lengthscale=1.7, nugget=1e-7),
        EnvConfig(height=6, width=7, n_robots=3, budget=8, obs_mode="gains"),
        EnvConfig(height=5, width=5, n_robots=4, budget=6, obs_mode="gains", reward="eq4"),
        EnvConfig(height=6, width=7, n_robots=4, budget=8, obs_mode="team_gains"),
        EnvConfig(height=5, width=5, n_robots=3, budget=6, obs_mode="team_gains", reward="eq4"),
        EnvConfig(height=3, width=3, n_robots=5, budget=7, starts="fixed", obs_mode="team_gains"),
        EnvConfig(
            height=12,
            width=12,
            n_robots=6,
            budget=9,
            lengthscale=1.7,
            nugget=1e-7,
            obs_mode="team_gains",
        ),
    ],
    ids=[
        "paper",
        "local-eq4",
        "global-ill-conditioned",
        "crowded",
        "12x12",
        "gains",
        "gains-eq4",
        "team-gains",
        "team-gains-eq4",
        "team-gains-crowded",
        "team-gains-12x12",
    ],
)
def test_vectorised_world_batch_equals_the_env_step_by_step(config):
    from suite.env import world_batch

    fast = world_batch(config, 5, vectorised=True)
    slow = world_batch(config, 5, vectorised=False)
    rng = np.random.default_rng(0)
    for seeds in (list(range(5)), [None] * 5, [7, 8, 9, 10, 11]):
        np.testing.assert_allclose(fast.reset(seeds), slow.reset(seeds), atol=1e-6)
        for _ in range(config.budget_moves):
            actions = rng.integers(0, 8, size=(5, config.n_robots))
            (oa, ra, da), (ob, rb, db) = fast.step(actions), slow.step(actions)
            np.testing.assert_allclose(ra, rb, rtol=0, atol=1e-9)
            np.testing.assert_allclose(oa, ob, atol=1e-6)
            assert da == db
        for w in range(5):
            assert fast.paths(w) == slow.paths(w)
            assert fast.start_cells(w) == slow.start_cells(w)
            assert fast.objective(w) == pytest.approx(slow.objective(w), abs=1e-9)
            np.testing.assert_allclose(
                fast.posterior_variance(w), slow.posterior_variance(w), atol=1e-10
            )
        np.testing.assert_allclose(fast.returns(), slow.returns(), atol=1e-9)


def test_world_batch_falls_back_where_it_cannot_vectorise():
    from suite.env import world_batch

    assert not world_batch(EnvConfig(height=5, width=5, n_robots=2, reward="diag"), 2).vectorised
    assert not world_batch(EnvConfig(height=40, width=30, n_robots=2, budget=2), 2).vectorised
    with pytest.raises(ValueError, match="vectorised: needs at most 1024 cells"):
        world_batch(EnvConfig(height=5, width=5, n_robots=2, reward="diag"), 2, vectorised=True)
    with pytest.raises(ValueError, match="n_worlds must be an integer ≥ 1"):
        world_batch(EnvConfig(), 0)


@pytest.mark.parametrize("reward", ["mi_gain", "eq4", "diag"])
def test_gains_input_is_each_moves_reward_by_direct_log_determinants(reward):
    """``obs_mode="gains"``: the last 8 entries of a robot's observation are the reward each move
    would earn given the cells visited so far (direct log-determinants), over the prior's best
    single-cell gain, 0 off the grid and on visited cells, clipped to [0, 1]."""
    from suite.env.env import gain_scale
    from suite.gp import reference as ref

    config = EnvConfig(height=5, width=6, n_robots=3, budget=5, obs_mode="gains", reward=reward)
    env = InfoSamplingEnv(config)
    obs, _ = env.reset(seed=3)
    sigma, scale = env.prior_covariance(), gain_scale(env.prior)
    rng = np.random.default_rng(0)
    seen_zero = seen_positive = 0
    while env.agents:
        visited = {r * config.width + c for r, c in env.visited_cells}
        for i, agent in enumerate(env.agents):
            got = obs[agent][-8:]
            for a, (dr, dc) in enumerate(MOVES):
                r, c = env.positions[i] + (dr, dc)
                if not (0 <= r < config.height and 0 <= c < config.width):
                    assert got[a] == 0.0
                    continue
                want = ref.reward(sigma, visited, r * config.width + c, reward, extended=True)
                assert got[a] == pytest.approx(np.clip(want / scale, 0, 1), abs=1e-6)
                seen_zero += want <= 0
                seen_positive += want > 0
        obs, *_ = env.step(dict(zip(env.agents, rng.integers(0, 8, size=3).tolist())))
    assert seen_zero and seen_positive
    assert env.observation_space("robot_0").shape == (3 + 2 * 25 + 8,)


@pytest.mark.parametrize("reward", ["mi_gain", "eq4", "diag"])
def test_team_gains_input_is_each_moves_reward_after_sspgs_earlier_moves(reward):
    """``obs_mode="team_gains"``: robot i's last 8 entries are the reward each move would earn
    given the visited cells and the cells deterministic SSPG moves robots 0..i−1 to in this
    timestep (all by direct log-determinants, SSPG's moves too), squashed by ½ (1 + tanh(g / s)),
    0 off the grid; after the last move, the gains given the visited cells alone."""
    from suite.env.env import gain_scale
    from suite.gp import reference as ref

    config = EnvConfig(
        height=5, width=6, n_robots=3, budget=5, obs_mode="team_gains", reward=reward
    )
    env = InfoSamplingEnv(config)
    obs, _ = env.reset(seed=3)
    sigma, scale = env.prior_covariance(), gain_scale(env.prior)
    rng = np.random.default_rng(1)
    seen_loss = 0
    while True:
        taken = {r * config.width + c for r, c in env.visited_cells}
        for i, agent in enumerate(env.possible_agents):
            want = np.full(8, -np.inf)
            for a, (dr, dc) in enumerate(MOVES):
                r, c = env.positions[i] + (dr, dc)
                if 0 <= r < config.height and 0 <= c < config.width:
                    cell = r * config.width + c
                    want[a] = ref.reward(sigma, taken, cell, reward, extended=True)
            ok = np.isfinite(want)
            expected = np.where(ok, 0.5 * (1 + np.tanh(np.where(ok, want, 0) / scale)), 0.0)
            np.testing.assert_allclose(obs[agent][-8:], expected, atol=1e-6)
            seen_loss += int((want[ok] < 0).sum())
            if env.agents:  # SSPG's move for this robot joins the state the next one sees
                best = np.flatnonzero(ok & (want >= want[ok].max() - 1e-9))[0]
                r, c = env.positions[i] + MOVES[best]
                taken.add(int(r * config.width + c))
        if not env.agents:
            break
        obs, *_ = env.step(dict(zip(env.agents, rng.integers(0, 8, size=3).tolist())))
    assert env.observation_space("robot_0").shape == (3 + 2 * 25 + 8,)


@pytest.mark.parametrize("reward", ["mi_gain", "eq4"])
def test_the_move_of_largest_team_gain_is_deterministic_sspgs(reward):
    """Played by its largest feature, the ``team_gains`` input is deterministic SSPG (the base
    policy of ``rollout``), move for move, on many random worlds."""
    from suite.env.rules import greedy_choice
    from suite.methods import make

    rng = np.random.default_rng(7)
    for case in range(12):
        h, w, n = (int(x) for x in rng.integers(3, 8, size=3))
        n = min(n, h * w - 1, 5)
        config = EnvConfig(
            height=h,
            width=w,
            n_robots=n,
            budget=int(rng.integers(3, 9)),
            reward=reward,
            obs_mode="team_gains",
        )
        env, base = InfoSamplingEnv(config), InfoSamplingEnv(config.replace(obs_mode="paper"))
        obs, _ = env.reset(seed=case)
        base_obs, _ = base.reset(seed=case)
        sspg = make("sspg", base.config, tie_break="first")
        sspg.reset(base, np.random.default_rng(0))
        while env.agents:
            mine = {
                a: int(greedy_choice(obs[a][-8:], env.on_grid(i)))
                for i, a in enumerate(env.possible_agents)
            }
            want = sspg.act(base, base_obs)
            assert mine == want, (case, env.timestep)
            obs, *_ = env.step(mine)
            base_obs, *_ = base.step(want)
        assert env.returns.sum() == pytest.approx(base.returns.sum(), abs=1e-12)
