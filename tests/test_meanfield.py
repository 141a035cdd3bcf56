"""The mean action and the parameter-shared VecEnv's SB3 contract."""

import numpy as np
import pytest
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

from suite.env import EnvConfig, InfoSamplingEnv
from suite.env.config import MOVES
from suite.meanfield import MeanFieldConfig, mean_action
from suite.vecenv import MeanFieldVecEnv

#: a logger that writes nothing and makes no folder
SILENT = Logger(folder=None, output_formats=[])

CFG = EnvConfig(height=6, width=5, n_robots=3, budget=4)


def _onehot(a):
    out = np.zeros(8)
    out[a] = 1.0
    return out


def test_mean_action_formula():
    actions = np.array([0, 2, 2, 7])
    pos = np.array([[0, 0], [0, 1], [5, 5], [0, 2]])
    mf = mean_action(actions, pos)
    np.testing.assert_allclose(mf[0], (_onehot(2) + _onehot(2) + _onehot(7)) / 3)
    np.testing.assert_allclose(mf[2], (_onehot(0) + _onehot(2) + _onehot(7)) / 3)
    with_self = mean_action(actions, pos, include_self=True)
    np.testing.assert_allclose(with_self[0], (_onehot(0) + 2 * _onehot(2) + _onehot(7)) / 4)
    near = mean_action(actions, pos, radius=1.0)
    np.testing.assert_allclose(near[0], _onehot(2))  # only robot 1 within 1 cell
    np.testing.assert_allclose(near[2], np.zeros(8))  # nobody near robot 2
    np.testing.assert_allclose(near[1], (_onehot(0) + _onehot(7)) / 2)
    np.testing.assert_allclose(mean_action(None, pos), np.zeros((4, 8)))
    assert np.allclose(mf.sum(axis=1), 1.0)


@pytest.mark.parametrize(
    "kwargs",
    [dict(radius=-1.0), dict(radius=float("nan")), dict(include_self=1), dict(zeroed="yes")],
)
def test_meanfield_config_errors(kwargs):
    with pytest.raises(ValueError, match="radius|include_self|zeroed must be True or False"):
        MeanFieldConfig(**kwargs)
    with pytest.raises(ValueError, match=r"meanfield: unknown options \['zero'\]"):
        MeanFieldConfig.from_dict({"zero": True})


def test_a_zeroed_mean_field_never_shows_the_teammates_actions(tmp_path):
    """zeroed: the VecEnv, the acting observation and MF-LSTM-DQN's own episodes carry zeros
    where the mean action goes, at every step; the option is saved with a model."""
    from suite.meanfield import MeanFieldObservation
    from suite.methods import METHODS
    from suite.methods.mf_lstm_dqn import MFLSTMDQN

    zeroed = MeanFieldConfig(zeroed=True)
    assert MeanFieldConfig.from_dict(zeroed.to_dict()) == zeroed
    assert MeanFieldConfig.from_dict({"include_self": False, "radius": None}) == MeanFieldConfig()
    venv = MeanFieldVecEnv(CFG, n_worlds=2, meanfield=zeroed)
    venv.seed(1)
    venv.reset()
    rng = np.random.default_rng(2)
    for _ in range(CFG.budget):
        obs, *_ = venv.step(rng.integers(0, 8, size=6))
        np.testing.assert_array_equal(obs[:, 3:11], 0.0)
    env = InfoSamplingEnv(CFG)
    obs, _ = env.reset(seed=0)
    observe = MeanFieldObservation(zeroed)
    observe.record([1, 2, 3])
    np.testing.assert_array_equal(observe(env, obs)[:, 3:11], 0.0)
    observe = MeanFieldObservation(MeanFieldConfig())
    observe.record([1, 2, 3])
    assert observe(env, obs)[:, 3:11].sum() > 0  # the same step, not zeroed
    model = MFLSTMDQN(CFG, n_worlds=2, seed=0, meanfield=zeroed)
    from suite.env.batch import world_batch

    episode, _, _ = model._collect(world_batch(CFG, 2), 0.5)
    np.testing.assert_array_equal(episode[..., 3:11], 0.0)
    assert MFLSTMDQN.load(model.save(tmp_path / "m")).meanfield == zeroed
    learner = METHODS["ppo"].train(CFG, 64, seed=0, meanfield=zeroed)
    assert learner.info["meanfield"]["zeroed"] is True
    assert METHODS["ppo"].load(learner.save(tmp_path / "p"), CFG).meanfield == zeroed


@pytest.mark.parametrize(
    "meanfield", [MeanFieldConfig(), MeanFieldConfig(True), MeanFieldConfig(radius=2.0)]
)
def test_mean_action_slice_after_every_step(meanfield):
    venv = MeanFieldVecEnv(CFG, n_worlds=2, meanfield=meanfield)
    venv.seed(3)
    obs = venv.reset()
    assert obs.shape == (6, 3 + 8 + 8) and obs.dtype == np.float32
    np.testing.assert_array_equal(obs[:, 3:11], 0.0)
    rng = np.random.default_rng(0)
    for t in range(CFG.budget):
        actions = rng.integers(0, 8, size=6)
        obs, _, dones, infos = venv.step(actions)
        # the admissible moves close every observation, as action_masks() gives them
        np.testing.assert_array_equal(obs[:, 11:] > 0.5, venv.action_masks())
        for w, world in enumerate(venv.worlds):
            block = slice(3 * w, 3 * w + 3)
            on_grid = [
                [0 <= r + dr < CFG.height and 0 <= c + dc < CFG.width for dr, dc in MOVES]
                for r, c in world.positions
            ]
            np.testing.assert_array_equal(obs[block, 11:], np.array(on_grid, dtype=np.float32))
            if t < CFG.budget - 1:
                want = mean_action(
                    actions[block], world.positions, meanfield.include_self, meanfield.radius
                )
                np.testing.assert_allclose(obs[block, 3:11], want, rtol=1e-6)
            else:  # the world was reset in this step: the terminal observation keeps the mean action
                term = np.stack([infos[j]["terminal_observation"] for j in range(3 * w, 3 * w + 3)])
                assert np.all(term[:, 2] == 0.0)  # no budget left
                assert np.allclose(term[:, 3:11].sum(axis=1), 1.0) or meanfield.radius is not None
                np.testing.assert_array_equal(obs[block, 3:11], 0.0)


def test_budget_end_is_a_termination_with_terminal_observation():
    venv = MeanFieldVecEnv(CFG, n_worlds=2)
    venv.reset()
    for t in range(CFG.budget):
        obs, rewards, dones, infos = venv.step(np.full(6, 4))
        assert dones.all() == (t == CFG.budget - 1)
        assert not any(info["TimeLimit.truncated"] for info in infos)
    assert all("terminal_observation" in info for info in infos)
    # one team-episode record per world, in its first robot's info
    n = CFG.n_robots
    assert [i for i, info in enumerate(infos) if "team_episode" in info] == [0, n]
    for w in range(2):
        record = infos[w * n]["team_episode"]
        assert record["team_return"] == pytest.approx(sum(record["robot_returns"]))
        assert len(record["robot_returns"]) == n
    np.testing.assert_allclose(obs[:, 2], 1.0)  # fresh episode: full budget left


class _Recording(MeanFieldVecEnv):
    """Records the rewards the learner was handed, step by step."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.seen = []

    def step_wait(self):
        out = super().step_wait()
        self.seen.append(out[1].copy())
        return out


@pytest.mark.parametrize("algo", ["ppo", "recurrent_ppo"])
def test_on_policy_learners_do_not_bootstrap_at_the_budget(algo):
    """SB3 adds γ·V(terminal observation) to the last reward of a truncated episode; a
    termination must leave every reward of the rollout exactly as the world gave it."""
    from sb3_contrib import RecurrentPPO
    from stable_baselines3 import PPO

    cls, policy = (PPO, "MlpPolicy") if algo == "ppo" else (RecurrentPPO, "MlpLstmPolicy")
    venv = _Recording(CFG, n_worlds=2)
    venv.seed(0)
    n_steps = 3 * CFG.budget  # three whole episodes per sub-env
    model = cls(policy, venv, n_steps=n_steps, batch_size=n_steps, n_epochs=1, seed=0, device="cpu")
    model.set_logger(SILENT)  # SB3's default logger would leave an SB3-<date> temp folder
    model.learn(total_timesteps=n_steps * venv.num_envs)
    seen = np.stack(venv.seen[:n_steps])
    assert np.abs(seen).max() > 0.1  # the rewards are real, so a bootstrap term would show
    np.testing.assert_array_equal(model.rollout_buffer.rewards, seen)
    starts = model.rollout_buffer.episode_starts
    assert starts[CFG.budget :: CFG.budget].all() and starts[1 : CFG.budget].sum() == 0


@pytest.mark.parametrize("algo", ["dqn", "qrdqn"])
def test_off_policy_learners_store_the_budget_end_as_done(algo):
    """With handle_timeout_termination (SB3's default) a truncation is stored as timeout=1 and
    bootstrapped; a termination is stored as done=1, timeout=0: the target is r alone."""
    from sb3_contrib import QRDQN
    from stable_baselines3 import DQN

    cls = DQN if algo == "dqn" else QRDQN
    venv = MeanFieldVecEnv(CFG, n_worlds=1)
    venv.seed(0)
    steps = 2 * CFG.budget
    model = cls("MlpPolicy", venv, learning_starts=10_000, seed=0, device="cpu")
    model.set_logger(SILENT)
    model.learn(total_timesteps=steps * venv.num_envs)
    buffer = model.replay_buffer
    dones = buffer.dones[: buffer.pos if not buffer.full else None]
    want = np.zeros_like(dones)
    want[CFG.budget - 1 :: CFG.budget] = 1.0
    np.testing.assert_array_equal(dones, want)
    assert not buffer.timeouts.any()


def test_seed_is_consumed_by_the_next_reset_and_reproduces():
    a, b = MeanFieldVecEnv(CFG, 3), MeanFieldVecEnv(CFG, 3)
    a.seed(7)
    b.seed(7)
    np.testing.assert_array_equal(a.reset(), b.reset())
    starts = [w.start_cells for w in a.worlds]
    assert starts[0] != starts[1]  # each world its own seed
    env = InfoSamplingEnv(CFG)
    env.reset(seed=7 + 3)  # world 1 gets seed + 1 * n_robots
    assert env.start_cells == starts[1]
    a.reset()  # the seed was used once: a second reset draws new starts
    assert [w.start_cells for w in a.worlds] != starts
    rng = np.random.default_rng(1)
    a.seed(9)
    b.seed(9)
    a.reset(), b.reset()
    for _ in range(10):  # through an auto-reset
        act = rng.integers(0, 8, size=9)
        ra, rb = a.step(act), b.step(act)
        np.testing.assert_array_equal(ra[0], rb[0])
        np.testing.assert_array_equal(ra[1], rb[1])


def test_rewards_are_the_worlds_rewards():
    venv = MeanFieldVecEnv(CFG, n_worlds=1)
    venv.seed(0)
    venv.reset()
    env = InfoSamplingEnv(CFG)
    env.reset(seed=0)
    rng = np.random.default_rng(2)
    for _ in range(CFG.budget):
        act = rng.integers(0, 8, size=3)
        _, rewards, _, _ = venv.step(act)
        _, want, *_ = env.step({f"robot_{i}": int(a) for i, a in enumerate(act)})
        np.testing.assert_allclose(rewards, [want[f"robot_{i}"] for i in range(3)], rtol=1e-6)


def test_vecmonitor_counts_whole_team_episodes():
    venv = VecMonitor(MeanFieldVecEnv(CFG, n_worlds=2))
    venv.seed(0)
    venv.reset()
    episodes = []
    for _ in range(3 * CFG.budget):
        _, _, dones, infos = venv.step(np.random.default_rng(0).integers(0, 8, size=6))
        n = CFG.n_robots
        episodes += [
            info["episode"] | {"team": infos[j - j % n]["team_episode"]["team_return"], "j": j}
            for j, info in enumerate(infos)
            if "episode" in info
        ]
    # 3 team episodes in each of 2 worlds: one record per robot, each the whole team episode
    assert len(episodes) == 3 * 2 * 3
    assert all(e["l"] == CFG.budget for e in episodes)
    for k in range(0, len(episodes), 3):
        team = episodes[k : k + 3]
        assert sum(e["r"] for e in team) == pytest.approx(team[0]["team"], abs=1e-4)


def test_vecnormalize_and_attribute_access():
    venv = VecNormalize(MeanFieldVecEnv(CFG, n_worlds=2))
    obs = venv.reset()
    assert obs.shape == (6, 19)
    venv.step(np.zeros(6, dtype=int))
    inner = venv.venv
    assert inner.get_attr("budget") == [CFG.budget] * 6
    assert inner.get_attr("timestep", indices=[0, 4]) == [1, 1]
    inner.set_attr("render_mode", "rgb_array", indices=[3])
    assert inner.get_attr("render_mode") == [None] * 3 + ["rgb_array"] * 3
    calls = inner.env_method("objective", indices=[0, 1, 2, 3])
    assert calls[0] == calls[1] == calls[2] and len(calls) == 4
    assert inner.env_is_wrapped(VecMonitor) == [False] * 6
    with pytest.raises(ValueError, match=r"indices must be in \[0, 5\]"):
        inner.get_attr("budget", indices=[6])
    with pytest.raises(ValueError, match="one action per sub-env"):
        inner.step(np.zeros(5, dtype=int))
    with pytest.raises(ValueError, match=r"actions must be integers in \[0, 7\]"):
        inner.step(np.full(6, 8))
    with pytest.raises(ValueError, match=r"actions must be integers in \[0, 7\]"):
        inner.step(np.full(6, -1))


@pytest.mark.parametrize("obs_mode", ["paper", "local", "global", "gains", "team_gains"])
def test_the_vectorised_vecenv_steps_as_the_env_by_env_one(obs_mode):
    cfg = EnvConfig(height=6, width=5, n_robots=3, budget=4, obs_mode=obs_mode)
    meanfield = MeanFieldConfig(radius=2.0)
    fast = MeanFieldVecEnv(cfg, n_worlds=3, meanfield=meanfield, vectorised=True)
    slow = MeanFieldVecEnv(cfg, n_worlds=3, meanfield=meanfield, vectorised=False)
    assert fast.batch.vectorised and not slow.batch.vectorised
    for venv in (fast, slow):
        venv.seed(7)
    np.testing.assert_allclose(fast.reset(), slow.reset(), atol=1e-6)
    assert fast.reset_infos == slow.reset_infos
    rng = np.random.default_rng(0)
    for _ in range(3 * cfg.budget):  # three episodes, two automatic resets
        actions = rng.integers(0, 8, size=9)
        (oa, ra, da, ia), (ob, rb, db, ib) = fast.step(actions), slow.step(actions)
        np.testing.assert_allclose(oa, ob, atol=1e-6)
        np.testing.assert_allclose(ra, rb, atol=1e-9)
        assert (da == db).all()
        for x, y in zip(ia, ib):
            assert x.keys() == y.keys() and x["cell"] == y["cell"]
            if "terminal_observation" in x:
                np.testing.assert_allclose(
                    x["terminal_observation"], y["terminal_observation"], atol=1e-6
                )
            if "team_episode" in x:
                assert x["team_episode"]["team_return"] == pytest.approx(
                    y["team_episode"]["team_return"], abs=1e-9
                )
    assert fast.get_attr("timestep") == slow.get_attr("timestep")
    assert fast.env_method("objective") == pytest.approx(slow.env_method("objective"), abs=1e-9)
