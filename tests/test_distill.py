"""Distilled rollout: worlds copied mid-episode, every move scored by the policy's completion
(checked against episodes played env by env), the soft targets, the fit, and the learner."""

import numpy as np
import pytest
import torch as th

from suite.env import EnvConfig
from suite.methods import METHODS
from suite.methods.distill import fit_scores, policy_scores, soft_targets
from suite.methods.masking import N_MOVES, admissible_np
from suite.vecenv import MeanFieldVecEnv

WORLD = EnvConfig(height=5, width=5, n_robots=3, budget=4, obs_mode="team_gains")


class FirstFeature:
    """A deterministic policy of the learner's input: the admissible move whose observation
    entry ``column + move`` is largest (the lowest move among ties), as SB3's ``predict``."""

    def __init__(self, column: int) -> None:
        self.column = column

    def predict(self, obs, deterministic=True):
        obs = np.asarray(obs)
        values = obs[:, self.column : self.column + N_MOVES] + 1e-3 * np.arange(N_MOVES)[::-1]
        return np.where(admissible_np(obs), values, -np.inf).argmax(axis=1), None


def _stepped(venv, actions):
    obs, rewards, dones, infos = venv.step(np.asarray(actions))
    return np.asarray(obs), rewards, dones, infos


@pytest.mark.parametrize("config", [WORLD, WORLD.replace(obs_mode="local", reward="eq4")])
def test_a_world_taken_mid_episode_steps_on_exactly_as_the_original(config):
    rng = np.random.default_rng(0)
    venv = MeanFieldVecEnv(config, n_worlds=3, vectorised=True)
    venv.seed(4)
    venv.reset()
    n = config.n_robots
    for _ in range(2):
        _stepped(venv, rng.integers(0, N_MOVES, 3 * n))
    copies = venv.take([2, 0, 2])  # world 2 twice
    before = venv.batch.returns()
    assert np.array_equal(
        copies._batch_obs(), venv._batch_obs()[np.r_[2 * n : 3 * n, 0:n, 2 * n : 3 * n]]
    )
    actions = rng.integers(0, N_MOVES, (3, n))
    obs, rewards, _, _ = _stepped(copies, actions.reshape(-1))
    assert np.array_equal(venv.batch.returns(), before)  # the original is untouched
    # the original's world 0 makes copy 1's moves and its world 2 copy 0's
    ref_obs, ref_rewards, _, _ = _stepped(venv, actions[[1, 2, 0]].reshape(-1))
    ref = np.split(ref_rewards, 3)
    assert np.array_equal(np.split(rewards, 3)[0], ref[2])
    assert np.array_equal(np.split(rewards, 3)[1], ref[0])
    assert np.array_equal(obs[:n], ref_obs[2 * n :]) and np.array_equal(obs[n : 2 * n], ref_obs[:n])
    assert copies.batch.objective(0) == venv.batch.objective(2)
    assert copies.batch.objective(1) == venv.batch.objective(0)
    assert copies.batch.paths(1) == venv.batch.paths(0)
    with pytest.raises(ValueError, match="indices in"):
        venv.take([3])


def _played_by_hand(config, seed, policy, trunk, t_star, i_star, move, horizon=None):
    """One episode env by env (``vectorised=False``): the moves ``trunk`` (T, n) before timestep
    ``t_star``; at ``t_star`` the trunk's moves for the robots before ``i_star``, ``move`` for
    it and the policy's for the rest; the policy's after. The team's return at the end, or
    after ``horizon`` timesteps from ``t_star`` on."""
    venv = MeanFieldVecEnv(config, n_worlds=1, vectorised=False)
    venv.seed(seed)
    obs = np.asarray(venv.reset())
    for t in range(config.budget_moves):
        if horizon is not None and t == t_star + horizon:
            return float(venv.batch.returns()[0].sum())
        actions = trunk[t].copy() if t < t_star else policy.predict(obs)[0]
        if t == t_star:
            actions[:i_star] = trunk[t, :i_star]
            actions[i_star] = move
        obs, _, dones, infos = _stepped(venv, actions)
    return infos[0]["team_episode"]["team_return"]


@pytest.mark.parametrize(
    ("trunk", "horizon"), [("rollout", None), ("policy", None), ("rollout", 2)]
)
def test_every_moves_score_is_the_objective_of_its_completion_by_the_policy(trunk, horizon):
    policy = FirstFeature(column=-2 * N_MOVES - N_MOVES)  # the 8 one-step gains of team_gains
    venv = MeanFieldVecEnv(WORLD, n_worlds=2, vectorised=True)
    venv.seed(7)
    got = policy_scores(venv, policy, horizon, trunk)
    e, n, T = 2, WORLD.n_robots, WORLD.budget_moves
    scores = got["scores"].reshape(T, e, n, N_MOVES)
    ok = admissible_np(got["obs"]).reshape(T, e, n, N_MOVES)
    assert np.all(np.isneginf(scores) == ~ok)
    chosen = got["rollout_moves"].reshape(T, e, n)
    base = got["policy_moves"].reshape(T, e, n)
    best = np.take_along_axis(scores, chosen[..., None], axis=3)[..., 0]
    # the rollout's move is the best-scored one, the policy's unless another is better
    assert np.allclose(best, scores.max(axis=3))
    kept = np.take_along_axis(scores, base[..., None], axis=3)[..., 0]
    assert np.all((chosen == base) | (best > kept + 1e-9))
    steps = [min(T - t, horizon or T) for t in range(T)]
    assert got["completion_robot_steps"] == sum(n * N_MOVES * e * n * k for k in steps)
    played = chosen if trunk == "rollout" else base
    checked = 0
    for t, i in [(0, 0), (1, 2), (T - 1, 1)]:  # the env-by-env episode, world 0 (seed 7)
        moves = played[:, 0].copy()
        moves[t, :i] = chosen[t, 0, :i]
        for move in np.flatnonzero(ok[t, 0, i]):
            expected = _played_by_hand(WORLD, 7, policy, moves, t, i, int(move), horizon)
            assert scores[t, 0, i, move] == pytest.approx(expected, abs=1e-8)
            checked += 1
    assert checked >= 10


def test_the_rollout_of_a_policy_never_earns_less_than_the_policy():
    """Bertsekas's cost improvement, exactly: the scores are exact and the best completion of
    one decision is a candidate of the next, so the rollout's episode earns at least the
    policy's own on every start, and exactly its last best score."""
    policy = FirstFeature(column=-2 * N_MOVES - N_MOVES)
    world = WORLD.replace(height=6, width=6, budget=5)
    venv = MeanFieldVecEnv(world, n_worlds=8, vectorised=True)
    venv.seed(3)
    got = policy_scores(venv, policy, trunk="rollout")
    venv.seed(3)
    own = policy_scores(venv, policy, trunk="policy")
    assert np.all(got["team_returns"] >= own["team_returns"] - 1e-9)
    assert np.any(got["team_returns"] > own["team_returns"] + 1e-6)  # it does improve somewhere
    last = got["scores"].reshape(world.budget_moves, 8, 3, N_MOVES)[-1, :, -1].max(axis=1)
    assert np.allclose(last, got["team_returns"], atol=1e-9)
    first = own["scores"].reshape(world.budget_moves, 8, 3, N_MOVES)[0, :, 0]
    policy_first = own["policy_moves"].reshape(world.budget_moves, 8, 3)[0, :, 0]
    assert np.allclose(first[np.arange(8), policy_first], own["team_returns"], atol=1e-9)


def test_soft_targets_keep_the_scores_order_on_admissible_moves_only():
    scores = np.array([[1e3, 1e3 + 0.1, -np.inf, 1e3 - 1, *[-np.inf] * 4]])
    p = soft_targets(scores, 0.1)
    assert p.sum() == pytest.approx(1.0) and np.all(p[0, [2, 4, 5, 6, 7]] == 0)
    assert p[0, 1] > p[0, 0] > p[0, 3] > 0
    assert p[0, 1] / p[0, 0] == pytest.approx(np.e)
    assert soft_targets(scores, 1e-4)[0, 1] == pytest.approx(1.0)  # τ → 0: the best move


def test_the_fit_moves_the_policy_to_the_targets():
    learner = METHODS["distilled_rollout"].train(
        WORLD, {"episodes": 1}, seed=0, hyperparameters={"rounds": 1, "epochs": 0}
    )
    policy = learner.model.policy
    rng = np.random.default_rng(1)
    venv = MeanFieldVecEnv(WORLD, n_worlds=4, vectorised=True)
    venv.seed(1)
    obs = np.asarray(venv.reset()).astype(np.float32)
    scores = np.where(admissible_np(obs), rng.normal(size=(len(obs), N_MOVES)), -np.inf)
    targets = soft_targets(scores, 0.5)
    before = fit_scores(policy, obs, targets, 0, 8, 1e-2, seed=0)
    after = fit_scores(policy, obs, targets, 300, 8, 1e-2, seed=0)
    assert after["fit_kl"] < 0.2 * before["fit_kl"] and after["fit_agreement"] > 0.9
    with th.no_grad():
        probs = policy.get_distribution(th.as_tensor(obs)).distribution.probs.numpy()
    assert np.all(probs[~admissible_np(obs)] < 1e-6)


def test_the_rounds_are_recorded_and_a_checkpoint_is_the_last_policy_fitted_within_it():
    learner = METHODS["distilled_rollout"].train(
        WORLD, {"episodes": 32}, seed=0, hyperparameters={"rounds": 2}, checkpoints=[15, 16, 20]
    )
    d = learner.info["distillation"]
    assert d["rounds"] == 2 and d["episodes"] == 32 and d["episodes_per_round"] == 16
    assert learner.info["timesteps"] == 32 * WORLD.robot_steps_per_episode
    assert len(d["policy_team_return_by_round"]) == 3
    assert len(d["scored_team_return_by_round"]) == 2 and d["trunk"] == "rollout"
    assert len(d["fits"]) == 2 and d["completion_robot_steps"] > 0 and d["scoring_seconds"] > 0
    assert {"rollout_agreement", "rollout_agreement_where_changed"} <= set(d["fits"][0])

    def weights(point=None):
        model = learner if point is None else learner.at_checkpoint(point)
        return [p.detach().numpy().copy() for p in model.model.policy.parameters()]

    same = lambda a, b: all(np.array_equal(x, y) for x, y in zip(a, b))  # noqa: E731
    # 15 episodes: no fit yet (π_0); 16 and 20: the fit on the first round's 16 episodes
    assert same(weights(16), weights(20)) and not same(weights(15), weights(16))
    assert not same(weights(20), weights())
    assert METHODS["distilled_rollout"].episodes_played(32, {"rounds": 2}) == 32
    assert METHODS["distilled_rollout"].episodes_played(40, {"rounds": 3}) == 3 * 16
    assert METHODS["distilled_rollout"].episodes_played(100, None) == 3 * 48


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"rounds": 0}, "rounds must be an integer"),
        ({"temperature": 0}, "temperature must be a number > 0"),
        ({"aggregate": "yes"}, "aggregate must be true or false"),
        ({"trunk": "expert"}, "trunk must be one of"),
        ({"horizon": 0}, "horizon"),
        ({"epochs": -1}, "epochs"),
        ({"beam": 2}, "not options of 'distilled_rollout'"),
    ],
)
def test_bad_options_are_refused_before_any_work(options, message):
    with pytest.raises(ValueError, match=message):
        METHODS["distilled_rollout"].train(WORLD, {"episodes": 1}, seed=0, hyperparameters=options)


def test_the_dry_run_costs_the_episodes_the_rounds_play():
    """A budget of 40 episodes in 3 rounds plays 3 batches of 16: the dry run costs 48."""
    from suite.study.dryrun import Rates, cell_cost

    world = WORLD.replace(height=19, width=19, n_robots=7, budget=None, budget_pct=40.0)
    rates = Rates(train_costs={"distilled_rollout": {(19, 19, 7, 21): (5.0, 100.0)}})
    cell = {
        "kind": "evaluate",
        "method": "distilled_rollout",
        "world": world.to_dict(),
        "seed": 0,
        "episodes": 1,
        "train": {"episodes": 40},
        "hyperparameters": METHODS["distilled_rollout"].resolve_hyperparameters({"rounds": 3}),
    }
    cost = cell_cost(cell, rates)
    assert cost.train_steps == 48 * world.robot_steps_per_episode
    two = cell_cost({**cell, "hyperparameters": {**cell["hyperparameters"], "rounds": 2}}, rates)
    assert two.train_steps == 2 * 32 * world.robot_steps_per_episode  # 20 a round: 2 batches


def test_a_callback_that_stops_training_stops_it_before_the_next_fit_and_a_bar_runs():
    """As SB3: ``on_step`` once per timestep of the episodes played (the count advanced by every
    sub-env), each world's record at its last step; a stop leaves the policy unfitted."""
    from suite.methods.callbacks import EpisodeLog

    cls = METHODS["distilled_rollout"]
    log = EpisodeLog(stop_after=16)
    learner = cls.train(WORLD, {"episodes": 48}, seed=0, callback=log)
    d = learner.info["distillation"]
    assert len(log.episodes) == 16 and d["episodes"] == 16 and d["fits"] == []
    steps = [r["robot_steps"] for r in log.episodes]
    assert steps == [16 * WORLD.robot_steps_per_episode] * 16  # all 16 end at the same step
    fresh = cls.train(WORLD, {"episodes": 1}, seed=0, hyperparameters={"epochs": 0})
    for a, b in zip(learner.model.policy.parameters(), fresh.model.policy.parameters()):
        assert th.equal(a, b)  # π_0: the same initial network, never fitted
    cls.train(WORLD, {"episodes": 1}, seed=0, progress_bar=True)  # SB3's bar reads the total
