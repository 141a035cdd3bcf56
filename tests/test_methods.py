"""Every registered method, picked up from the registry; the baselines' defining behaviour."""

import json

import numpy as np
import pytest

from suite.env import EnvConfig, InfoSamplingEnv
from suite.evaluate import evaluate, method_rng
from suite.gp import reference as ref
from suite.methods import METHODS, Method, make, register

TINY = EnvConfig(height=6, width=7, n_robots=3, budget=5, starts="fixed")
#: every method that plays without learning (a certified bound, such as ``certified_bound``, plays
#: nothing: tests/test_certified.py covers it)
HEURISTICS = sorted(
    name for name, cls in METHODS.items() if not cls.learns and not getattr(cls, "certifies", False)
)


@pytest.mark.parametrize("name", HEURISTICS)
def test_smoke_every_heuristic(name):
    rows = evaluate(TINY, name, episodes=2, seed=0)
    assert len(rows) == 2 * TINY.n_robots
    assert set(rows["method"]) == {name}
    assert np.isfinite(rows["objective"]).all()


@pytest.mark.parametrize("name", HEURISTICS)
def test_determinism_every_heuristic(name):
    a = evaluate(TINY.replace(starts="random"), name, episodes=3, seed=11)
    b = evaluate(TINY.replace(starts="random"), name, episodes=3, seed=11)
    cols = [c for c in a.columns if c != "episode_seconds"]
    assert a[cols].equals(b[cols])


def test_every_method_sees_the_same_starts():
    cfg = TINY.replace(starts="random")
    starts = {
        name: evaluate(cfg, name, episodes=4, seed=5)["path"].map(lambda p: p.split("]")[0])
        for name in HEURISTICS
    }
    first = starts[HEURISTICS[0]].tolist()
    assert all(s.tolist() == first for s in starts.values())


def test_rw_moves_to_uniform_on_grid_neighbours():
    cfg = EnvConfig(height=4, width=4, n_robots=1, budget=1, starts=[(0, 0)])
    env = InfoSamplingEnv(cfg)
    method = make("rw", cfg)
    counts = np.zeros(8)
    for seed in range(600):
        obs, _ = env.reset(seed=0)
        method.reset(env, method_rng(seed))
        counts[method.act(env, obs)["robot_0"]] += 1
    assert counts[[0, 1, 5, 6, 7]].sum() == 0  # off the grid from the corner
    assert counts[[2, 3, 4]].min() > 150  # E, SE, S about 200 each


def test_sspg_takes_the_best_immediate_reward_given_earlier_robots():
    cfg = EnvConfig(height=5, width=6, n_robots=3, budget=4, starts=[(0, 0), (0, 1), (3, 3)])
    env = InfoSamplingEnv(cfg)
    obs, _ = env.reset(seed=0)
    method = make("sspg", cfg)
    method.reset(env, method_rng(0))
    sigma = env.prior_covariance()
    while env.agents:
        visited = {r * cfg.width + c for r, c in env.visited_cells}
        positions = env.positions.copy()
        actions = method.act(env, obs)
        for i in range(cfg.n_robots):
            # direct rewards of every on-grid move of robot i, given the robots before it
            options = {}
            for a in np.flatnonzero(env.on_grid(i)):
                r, c = positions[i] + np.array(
                    [(-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1)][a]
                )
                options[a] = ref.reward(sigma, visited, r * cfg.width + c, "mi_gain")
            chosen = actions[f"robot_{i}"]
            assert options[chosen] >= max(options.values()) - 1e-8
            r, c = positions[i] + np.array(
                [(-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1)][chosen]
            )
            visited.add(int(r * cfg.width + c))
        obs, *_ = env.step(actions)


def test_sspg_beats_rw_by_the_measured_margin():
    # measured over start seeds 0-2, 20 episodes each: SSPG/RW = 2.67, 2.58, 2.03
    cfg = EnvConfig(height=10, width=10, n_robots=4, starts="fixed", start_seed=0)
    sspg = evaluate(cfg, "sspg", episodes=20, seed=0).groupby("episode")["objective"].first()
    rw = evaluate(cfg, "rw", episodes=20, seed=0).groupby("episode")["objective"].first()
    assert sspg.mean() >= 1.8 * rw.mean()
    assert sspg.min() > rw.median()


def test_registry_rejects_unknown_and_duplicate_names():
    with pytest.raises(ValueError, match=r"method must be one of \["):
        make("nope", TINY)
    with pytest.raises(ValueError, match="already registered"):

        @register
        class Fake(Method):
            name = "rw"
            summary = "a second rw"

            def act(self, env, observations):
                return {}

    with pytest.raises(ValueError, match="has no summary"):

        @register
        class Unsummarised(Method):
            name = "unsummarised"

            def act(self, env, observations):
                return {}

    with pytest.raises(ValueError, match="takes no options"):
        make("rw", TINY, temperature=3)


# ------------------------------------------------------------------------------------- rollout
def _small_worlds(count, seed=0):
    """Random small worlds: shapes 3-8 × 3-8, 1-4 robots, 2-6 moves, random starts, both exact
    rewards and a range of lengthscales."""
    rng = np.random.default_rng(seed)
    for case in range(count):
        height, width = (int(x) for x in rng.integers(3, 9, size=2))
        yield (
            case,
            EnvConfig(
                height=height,
                width=width,
                n_robots=int(rng.integers(1, min(4, height * width) + 1)),
                budget=int(rng.integers(2, 7)),
                lengthscale=float(rng.uniform(0.6, 1.5)),
                reward=("mi_gain", "eq4")[case % 2],
                starts="random",
            ),
        )


def test_rollout_never_earns_less_than_deterministic_sspg_on_the_same_episode():
    """The cost-improvement guarantee (``suite.methods.rollout``): on every episode the rollout's
    team return (the objective, with ``mi_gain``) is at least deterministic SSPG's from the same
    starts; on many it is more."""
    from suite.evaluate import run_episode

    better = 0
    for case, cfg in _small_worlds(80):
        env = InfoSamplingEnv(cfg)
        base = run_episode(env, make("sspg", cfg, tie_break="first"), case)["team_return"]
        ours = run_episode(env, make("rollout", cfg), case)["team_return"]
        assert ours >= base - 1e-9, (case, cfg, ours, base)
        better += ours > base + 1e-6
    assert better >= 20, f"rollout improved on only {better} of 80 episodes"


def test_rollout_completion_is_deterministic_sspg():
    """The planner's batched completion from an episode's start is the env's deterministic SSPG:
    the same paths and, to rounding, the same rewards."""
    from suite.env.rules import move_table
    from suite.evaluate import run_episode
    from suite.gp.batched import BatchedPlan, PlanStart
    from suite.methods.rollout import greedy_step

    for case, cfg in _small_worlds(30, seed=1):
        env = InfoSamplingEnv(cfg)
        want = run_episode(env, make("sspg", cfg, tie_break="first"), case)
        env.reset(seed=case)
        planner = make("rollout", cfg)
        base = planner._sync(env)
        plan = BatchedPlan(PlanStart(base), 2, cfg.n_robots * cfg.budget_moves)
        here = env.positions[:, 0] * cfg.width + env.positions[:, 1]
        cells = np.repeat(here[None], 2, axis=0)
        table = move_table(cfg.height, cfg.width)
        paths = [[tuple(p)] for p in env.positions]
        total = np.zeros(2)
        for _ in range(cfg.budget_moves):
            plan.begin_timestep(cfg.n_robots)
            for j in range(cfg.n_robots):
                total += greedy_step(plan, cells, j, table, 1e-12)
                paths[j].append(divmod(int(cells[0, j]), cfg.width))
            plan.end_timestep()
        assert [list(map(list, p)) for p in paths] == want["paths"]
        assert total == pytest.approx([want["team_return"]] * 2, abs=1e-9)


def test_rollout_options_and_episodes_it_did_not_start():
    cfg = EnvConfig(height=7, width=8, n_robots=3, budget=6, starts="random")
    env = InfoSamplingEnv(cfg)
    # a horizon past the episode's end is the full rollout; width 1 is the base policy
    for options, same_as in [
        ({"horizon": 50}, ("rollout", {})),
        ({"width": 1}, ("sspg", {"tie_break": "first"})),
    ]:
        for seed in range(5):
            a = evaluate(cfg, make("rollout", cfg, **options), episodes=1, seed=seed)
            b = evaluate(cfg, make(same_as[0], cfg, **same_as[1]), episodes=1, seed=seed)
            assert a["path"].tolist() == b["path"].tolist()
    # short horizons and narrow widths are valid policies that still beat random waypoint
    for options in [{"horizon": 1}, {"horizon": 2, "width": 3}]:
        rows = evaluate(cfg, make("rollout", cfg, **options), episodes=4, seed=3)
        rw = evaluate(cfg, "rw", episodes=4, seed=3)
        assert rows["objective"].mean() > rw["objective"].mean()
    # a planner handed an episode part-way through (SSPG moved first) acts as one that saw it all
    obs, _ = env.reset(seed=4)
    sspg, whole = make("sspg", cfg), make("rollout", cfg)
    sspg.reset(env, method_rng(4))
    whole.reset(env, method_rng(4))
    for _ in range(2):
        whole.act(env, obs)
        obs, *_ = env.step(sspg.act(env, obs))
    late = make("rollout", cfg)
    late.reset(env, method_rng(4))
    while env.agents:
        actions = whole.act(env, obs)
        assert late.act(env, obs) == actions
        obs, *_ = env.step(actions)


def test_rollout_and_sspg_reject_bad_options_by_name():
    for options, match in [
        ({"horizon": 0}, "horizon must be an integer ≥ 1"),
        ({"width": 9}, r"width must be an integer in \[1, 8\]"),
        ({"tie_tol": -1.0}, "tie_tol must be a finite number ≥ 0"),
        ({"improve_tol": float("nan")}, "improve_tol must be a finite number ≥ 0"),
    ]:
        with pytest.raises(ValueError, match=match):
            make("rollout", TINY, **options)
    with pytest.raises(ValueError, match="rollout needs a dense grid"):
        make("rollout", TINY.replace(reward="diag"))
    with pytest.raises(ValueError, match=r"tie_break must be one of \('random', 'first'\)"):
        make("sspg", TINY, tie_break="last")


def test_deterministic_sspg_ignores_the_episode_generator():
    cfg = EnvConfig(height=5, width=5, n_robots=2, budget=6, starts=[(2, 2), (0, 0)])
    env = InfoSamplingEnv(cfg)
    paths = set()
    for seed in range(4):
        obs, _ = env.reset(seed=0)
        method = make("sspg", cfg, tie_break="first")
        method.reset(env, method_rng(seed))
        while env.agents:
            obs, *_ = env.step(method.act(env, obs))
        paths.add(str(env.paths))
    assert len(paths) == 1


@pytest.mark.parametrize(
    "method, options",
    [
        ("sspg", {}),
        ("sspg", {"tie_break": "first"}),
        ("sspg", {"epsilon": 0.3}),
        ("rw", {}),
        ("rollout", {}),
        ("rollout", {"width": 2, "horizon": 2}),
    ],
)
def test_episodes_played_together_are_the_episodes_played_alone(method, options):
    """``evaluate`` plays a seed's episodes together where the method has ``act_worlds`` (SSPG
    and RW 32 at a time, the rollout up to 16): the rows are those of the episodes played one at
    a time by ``run_episode`` through ``act``: the same paths and objectives, each episode
    drawing from its own generator, the returns to 1e-12."""
    from suite.evaluate import run_episode
    from suite.seeding import episode_seeds

    episodes = 6 if method == "rollout" else 40  # 40: SSPG's and RW's batches of 32 and 8
    for case, cfg in _small_worlds(3 if method == "rollout" else 6, seed=21):
        policy = make(method, cfg, **options)
        assert policy.episodes_together(cfg) > 1
        together = evaluate(cfg, policy, episodes, seed=case)
        env = InfoSamplingEnv(cfg)
        alone = [
            run_episode(env, make(method, cfg, **options), s) for s in episode_seeds(case, episodes)
        ]
        teams = together.groupby("episode", sort=True)
        for (_, rows), want in zip(teams, alone):
            assert [json.loads(p) for p in rows["path"]] == want["paths"]
            assert rows["objective"].iloc[0] == want["objective"]
            np.testing.assert_allclose(rows["robot_return"], want["robot_returns"], atol=1e-12)


def test_a_decoding_wrapper_plays_its_episodes_alone():
    """``SymmetricDecoding`` acts as the method it wraps but has no ``act_worlds``: ``evaluate``
    plays its episodes one at a time, and they are its episodes played by ``run_episode``."""
    from suite.evaluate import run_episode
    from suite.methods.symmetry import decoded
    from suite.seeding import episode_seeds

    cfg = EnvConfig(height=5, width=5, n_robots=2, budget=4, starts="random")
    rows = evaluate(cfg, decoded(make("sspg", cfg), "symmetric"), 3, seed=4)
    env = InfoSamplingEnv(cfg)
    for (_, team), s in zip(rows.groupby("episode"), episode_seeds(4, 3)):
        want = run_episode(env, decoded(make("sspg", cfg), "symmetric"), s)
        assert [json.loads(p) for p in team["path"]] == want["paths"]
