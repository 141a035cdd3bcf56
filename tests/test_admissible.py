"""Admissible moves (the paper's A(v), issue 30): every learner acts among the on-grid king moves
only, in acting and in its learning targets, and its evaluation paths never stay in place."""

import json

import numpy as np
import pandas as pd
import pytest
import torch as th

from suite.aggregate import off_grid_share, steps_in_place
from suite.env import EnvConfig, InfoSamplingEnv
from suite.episodes import evaluate
from suite.methods import METHODS, learner
from suite.methods.masking import FILL, admissible, masked

SMALL = EnvConfig(height=5, width=5, n_robots=3, budget=6, lengthscale=1.0, starts="random")
LEARNERS = sorted(m for m, c in METHODS.items() if c.learns)
#: every learner with the comparison's two inputs (PPO-residual's are its own)
CASES = [
    (m, mode)
    for m in LEARNERS
    for mode in (METHODS[m].obs_modes or ("paper", "local"))[:2]
    if mode in ("paper", "local", "team_gains", "gains")
]


def test_steps_in_place_counts_the_moves_that_left_a_robot_where_it_was():
    assert steps_in_place([[0, 0], [0, 1], [0, 1], [1, 1], [1, 1]]) == 2
    assert steps_in_place([[2, 2]]) == 0
    rows = pd.DataFrame(
        {
            "method": ["a", "a", "b"],
            "obs_mode": ["paper"] * 3,
            "path": [json.dumps(p) for p in ([[0, 0], [0, 0]], [[1, 1], [1, 2]], [[0, 0], [1, 1]])],
        }
    )
    share = off_grid_share(rows).set_index("method")["off_grid"]
    assert share["a"] == 0.5 and share["b"] == 0.0


def test_the_env_gives_each_robot_its_action_mask_the_pettingzoo_way():
    env = InfoSamplingEnv(SMALL, starts=[(0, 0), (2, 2), (4, 3)])
    _, infos = env.reset(seed=0)
    corner, inside, edge = (infos[f"robot_{i}"]["action_mask"] for i in range(3))
    assert corner.dtype == np.int8
    # N, NE, E, SE, S, SW, W, NW from (0, 0): only E, SE and S stay on the grid
    assert corner.tolist() == [0, 0, 1, 1, 1, 0, 0, 0]
    assert inside.tolist() == [1] * 8
    assert edge.tolist() == [1, 1, 1, 0, 0, 0, 1, 1]
    # an off-grid action sent by hand keeps its documented effect: in place, 0 earned
    _, rewards, *_ = env.step({"robot_0": 0, "robot_1": 0, "robot_2": 4})
    assert env.positions[0].tolist() == [0, 0] and rewards["robot_0"] == 0.0


def test_masks_put_the_inadmissible_moves_out_of_every_max_and_distribution():
    obs = th.zeros(2, 5 + 8)
    obs[0, -8:] = th.tensor([0, 0, 1, 1, 1, 0, 0, 0], dtype=th.float32)
    # no admissible move at all (no such cell on a real grid): every move allowed
    mask = admissible(obs)
    assert mask[0].tolist() == [False, False, True, True, True, False, False, False]
    assert mask[1].all()
    q = th.tensor([[9.0, 8.0, 1.0, 2.0, 3.0, 7.0, 6.0, 5.0]] * 2)
    out = masked(q, mask)
    assert out[0].argmax() == 4 and out[0].max() == 3.0 and out[0, 0] == FILL
    assert out[1].argmax() == 0  # unmasked where nothing is admissible
    # a Boltzmann target stays finite: 0 · FILL = 0
    value = (th.softmax(out / 0.1, dim=-1) * out).sum(-1)
    assert th.isfinite(value).all() and value[0] == pytest.approx(3.0, abs=1e-3)


def _policy_probs(method, config):
    """The trained policy's action distribution (SB3 learners) or Q-values at a corner state."""
    model = learner(method).train(config, 600, seed=0).model
    venv_obs = np.zeros((1, model.observation_space.shape[0]), np.float32)
    venv_obs[0, -8:] = [0, 0, 1, 1, 1, 0, 0, 0]
    return model, venv_obs


@pytest.mark.parametrize("method", ["dqn", "qrdqn"])
def test_value_learners_bootstrap_from_the_admissible_max(method):
    """The networks online and target alike give FILL to inadmissible moves, so the target's max
    (SB3's ``q_net_target(next_obs).max``) is over admissible moves, and so is every action."""
    model, obs = _policy_probs(method, SMALL.replace(obs_mode="paper"))
    t = th.as_tensor(obs)
    nets = (
        (model.q_net, model.q_net_target)
        if method == "dqn"
        else (model.quantile_net, model.quantile_net_target)
    )
    for net in nets:
        values = net(t)
        values = values if method == "dqn" else values.mean(dim=1)
        assert (values[0, [0, 1, 5, 6, 7]] == FILL).all()
        assert values[0, [2, 3, 4]].gt(FILL / 2).all()
    # ε = 1: every random action is admissible
    model.exploration_rate = 1.0
    draws = np.concatenate([model.predict(obs, deterministic=False)[0] for _ in range(200)])
    assert set(draws.tolist()) == {2, 3, 4}


@pytest.mark.parametrize("method", ["ppo", "recurrent_ppo", "ppo_residual"])
def test_actor_critics_sample_and_score_among_admissible_moves(method):
    mode = "team_gains" if method == "ppo_residual" else "paper"
    model, obs = _policy_probs(method, SMALL.replace(obs_mode=mode))
    t = th.as_tensor(obs)
    if method == "recurrent_ppo":
        shape = (model.policy.lstm_actor.num_layers, 1, model.policy.lstm_actor.hidden_size)
        zeros = (th.zeros(shape), th.zeros(shape))
        from sb3_contrib.common.recurrent.type_aliases import RNNStates

        actor, both = (zeros, th.ones(1)), (RNNStates(zeros, zeros), th.ones(1))
    else:
        actor = both = ()
    with th.no_grad():
        dist = model.policy.get_distribution(t, *actor)
        dist = dist[0] if isinstance(dist, tuple) else dist
        probs = dist.distribution.probs[0]
        _, log_prob, entropy = model.policy.evaluate_actions(t, th.tensor([0]), *both)
    assert probs[[0, 1, 5, 6, 7]].sum().item() < 1e-12
    assert probs[[2, 3, 4]].sum().item() == pytest.approx(1.0)
    assert log_prob.item() < -1e6 and th.isfinite(entropy).all()
    draws = [model.predict(obs, deterministic=False)[0][0] for _ in range(200)]
    assert set(np.asarray(draws).tolist()) <= {2, 3, 4}


def test_mf_lstm_dqn_bootstraps_and_explores_among_admissible_moves():
    from suite.methods.mf_lstm_dqn import MFLSTMDQN

    model = MFLSTMDQN(SMALL, learning_starts=1)
    model.learn(4)
    x = th.zeros(1, SMALL.n_robots, 2, model.input_dim)
    x[..., -8:] = th.tensor([0, 0, 1, 1, 1, 0, 0, 0], dtype=th.float32)
    for net in (model.q_net, model.q_target):
        q, _ = net(x)
        assert (q[..., [0, 1, 5, 6, 7]] == FILL).all() and q[..., [2, 3, 4]].gt(FILL / 2).all()
    obs = x[0, :, 0].numpy()
    draws = np.concatenate([model._random_moves(obs) for _ in range(100)])
    assert set(draws.tolist()) == {2, 3, 4}
    # the recorded training episodes stayed on the grid, exploration included
    assert (model._replay.obs[: model._replay.size, :, :-1, -8:] >= 0).all()


@pytest.mark.parametrize("method, mode", CASES)
def test_no_learner_ever_moves_off_the_grid(method, mode):
    """Every learner, both inputs, trained briefly and evaluated: no robot-step in place (today's
    record: 18–48% with the paper's input at paper scale)."""
    config = SMALL.replace(obs_mode=mode)
    budget = {"episodes": 24} if METHODS[method].trains_in == "episodes" else 1600
    hyper = {"imitation": {"episodes": 4, "epochs": 1}} if method == "ppo_imitation" else None
    policy = learner(method).train(config, budget, seed=1, hyperparameters=hyper)
    rows = evaluate(config, policy, episodes=6, seed=2)
    share = off_grid_share(rows)
    assert share["steps"].sum() == 6 * config.robot_steps_per_episode
    assert share["off_grid"].max() == 0.0, share


def test_mf_lstm_dqn_defaults_to_one_network_per_robot_and_its_config_says_so(tmp_path):
    """The paper's Qⁱ (Eq. 7): one recurrent Q-network per robot unless ``shared = true``; the
    run's config.json records the resolved option and every row says which (``networks``)."""
    cls = learner("mf_lstm_dqn")
    policy = cls.train(SMALL, {"episodes": 4}, seed=0, out_dir=tmp_path / "run")
    assert len(policy.model.q_net.nets) == SMALL.n_robots
    saved = json.loads((tmp_path / "run" / "config.json").read_text())
    assert saved["hyperparameters"]["shared"] is False
    assert cls.row_columns({}) == {"networks": "per robot"}
    assert cls.row_columns({"shared": True}) == {"networks": "shared"}
    shared = cls.train(SMALL, {"episodes": 4}, seed=0, hyperparameters={"shared": True})
    assert len(shared.model.q_net.nets) == 1
    from suite.labels import labels

    rows = pd.DataFrame(
        {
            "method": ["mf_lstm_dqn"] * 2,
            "obs_mode": ["paper"] * 2,
            "networks": ["per robot", "shared"],
        }
    )
    assert labels(rows).tolist() == [
        "MF-LSTM-DQN (paper input)",
        "MF-LSTM-DQN (paper input), shared network",
    ]


def test_a_model_copied_alone_acts_as_with_its_config_json(tmp_path):
    """Issue 33, item 1: the run's record is inside model.zip, so a copy without config.json keeps
    its mean-field options (here zeroed) and its world check; one with neither is refused."""
    import shutil

    from suite.meanfield import MeanFieldConfig

    config = SMALL.replace(obs_mode="paper")
    zeroed = MeanFieldConfig(zeroed=True)
    cls = learner("dqn")
    cls.train(config, 800, seed=0, out_dir=tmp_path / "run", meanfield=zeroed)
    alone = tmp_path / "copy"
    alone.mkdir()
    shutil.copy(tmp_path / "run" / "model.zip", alone / "model.zip")
    with_config = cls.load(tmp_path / "run" / "model.zip", config)
    copied = cls.load(alone / "model.zip", config)
    assert copied.meanfield == zeroed == with_config.meanfield
    a = evaluate(config, with_config, episodes=3, seed=4)
    b = evaluate(config, copied, episodes=3, seed=4)
    pd.testing.assert_frame_equal(
        a.drop(columns="episode_seconds"), b.drop(columns="episode_seconds")
    )
    with pytest.raises(ValueError, match="obs_mode='paper'"):
        cls.load(alone / "model.zip", config.replace(obs_mode="local"))
    with pytest.raises(ValueError, match="is a folder; give the model file in it"):
        cls.load(alone, config)
    # a model that carries no record and has no config.json beside it: refused with the reason
    model = copied.model
    del model.suite_info
    model.save(tmp_path / "bare.zip")
    with pytest.raises(ValueError, match="carries no record of its training"):
        cls.load(tmp_path / "bare.zip", config)


def test_a_label_names_one_training_stage_in_its_own_unit():
    """The uncertainty study's stages are episodes (their robot-steps follow from them); the
    comparison's checkpoint is in robot-steps: one suffix each, never both."""
    from suite.labels import labels, style_of

    episodes = pd.DataFrame(
        {
            "method": ["mf_lstm_dqn"] * 2,
            "obs_mode": ["paper"] * 2,
            "train_episodes": [50, 4253],
            "train_timesteps": [7000, 595420],
        }
    )
    assert labels(episodes).tolist() == [
        "MF-LSTM-DQN (paper input) after 50 episodes",
        "MF-LSTM-DQN (paper input) after 4253 episodes",
    ]
    steps = pd.DataFrame(
        {
            "method": ["ppo", "ppo", "sspg"],
            "obs_mode": ["paper", "paper", "paper"],
            "train_episodes": [None, None, None],
            "train_timesteps": [200000, 450000, None],
        }
    )
    found = labels(steps).tolist()
    assert found == [
        "PPO (paper input) after 200,000 robot-steps",
        "PPO (paper input) after 450,000 robot-steps",
        "SSPG",
    ]
    assert style_of(found[0]) == style_of("PPO (paper input)")
    # one budget of 96 episodes at two team sizes: as many robot-steps as each team makes, but
    # one training stage, so no suffix (it used to split the label by robot count)
    teams = pd.DataFrame(
        {
            "method": ["distilled_rollout"] * 2 + ["ppo"] * 2,
            "obs_mode": ["team_gains"] * 2 + ["paper"] * 2,
            "n_robots": [3, 10, 3, 10],
            "train_episodes": [96, 96, None, None],
            "train_timesteps": [96 * 144, 96 * 140, 450000, 450000],
        }
    )
    only_steps = pd.DataFrame(
        {"method": ["ppo"] * 2, "obs_mode": ["paper"] * 2, "train_timesteps": [1000, 2000]}
    )
    assert labels(only_steps).tolist() == [
        "PPO (paper input) after 1,000 robot-steps",
        "PPO (paper input) after 2,000 robot-steps",
    ]
    assert labels(teams).tolist() == [
        "Distilled rollout (with patches and SSPG-sequential gains)",
        "Distilled rollout (with patches and SSPG-sequential gains)",
        "PPO (paper input)",
        "PPO (paper input)",
    ]
