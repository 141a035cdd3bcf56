"""MF-LSTM-DQN specifics: recurrent acting, the stored best episode, callbacks, options."""

import json

import numpy as np
import pandas as pd
import pytest
import torch

from suite.env import EnvConfig, InfoSamplingEnv
from suite.evaluate import evaluate
from suite.evaluate import main as evaluate_main
from suite.meanfield import MeanFieldConfig, MeanFieldObservation
from suite.methods import METHODS
from suite.methods.callbacks import EpisodeLog
from suite.methods.mf_lstm_dqn import MFLSTMDQN

CFG = EnvConfig(height=5, width=6, n_robots=3, budget=5, starts="fixed")


def test_step_by_step_acting_equals_the_sequence_forward():
    model = MFLSTMDQN(CFG, seed=1)
    env = InfoSamplingEnv(CFG)
    obs, _ = env.reset(seed=0)
    observe = MeanFieldObservation()
    state, start, xs, qs_actions = None, np.ones(3, dtype=bool), [], []
    while env.agents:
        x = observe(env, obs)
        xs.append(x)
        actions, state = model.predict(x, state, start)
        start = np.zeros(3, dtype=bool)
        qs_actions.append(actions)
        observe.record(actions)
        obs, *_ = env.step({a: int(v) for a, v in zip(env.agents, actions)})
    seq = torch.from_numpy(np.stack(xs, axis=1)[None])  # (1, n, T, d)
    with torch.no_grad():
        q, _ = model.q_net(seq)
    np.testing.assert_array_equal(q[0].argmax(-1).numpy().T, np.stack(qs_actions))


def test_episode_start_resets_the_state():
    model = MFLSTMDQN(CFG, seed=2)
    x = np.random.default_rng(0).random((3, model.input_dim)).astype(np.float32)
    a0, s0 = model.predict(x)
    _, s1 = model.predict(x, s0)
    a2, s2 = model.predict(x, s1, episode_start=np.ones(3, dtype=bool))
    np.testing.assert_array_equal(a0, a2)
    np.testing.assert_allclose(s0[0], s2[0], atol=1e-6)


def test_best_episode_is_kept_and_replayed(tmp_path):
    learner = METHODS["mf_lstm_dqn"].train(CFG, {"episodes": 40}, seed=0, out_dir=tmp_path)
    best = learner.model.best_episode
    teams = [e["team_return"] for e in learner.model.episode_log]
    assert best["team_return"] == max(teams) and len(teams) == 40
    replay = METHODS["mf_lstm_dqn"].load(tmp_path / "model.zip", CFG, solution="best_episode")
    rows = evaluate(CFG, replay, episodes=2, seed=0)
    assert rows["objective"].iloc[0] == pytest.approx(best["objective"], abs=1e-9)
    assert [json.loads(p) for p in rows[rows.episode == 0].sort_values("robot")["path"]] == best[
        "paths"
    ]
    with pytest.raises(ValueError, match="needs the start cells"):
        METHODS["mf_lstm_dqn"].load(
            tmp_path / "model.zip", CFG.replace(starts="random"), solution="best_episode"
        )
    out = tmp_path / "rows.csv"
    evaluate_main(
        [
            "--method",
            "mf_lstm_dqn",
            "--model",
            str(tmp_path / "model.zip"),
            "--solution",
            "best_episode",
            "--height",
            "5",
            "--width",
            "6",
            "--robots",
            "3",
            "--budget",
            "5",
            "--starts",
            "fixed",
            "--episodes",
            "1",
            "--out",
            str(out),
            "--no-progress",
        ]
    )
    assert set(pd.read_csv(out)["solution"]) == {"best_episode"}


def test_callback_sees_every_episode_and_can_stop():
    log = EpisodeLog(stop_after=20)
    model = MFLSTMDQN(CFG, n_worlds=4, seed=0)
    model.learn(100, callback=log)
    seen = log.episodes
    assert 20 <= len(seen) <= 24 and model.num_episodes == len(seen)
    assert [e["episode"] for e in seen] == list(range(1, len(seen) + 1))
    assert all(len(info["robot_returns"]) == 3 for info in seen)
    assert seen[0]["team_return"] == pytest.approx(sum(seen[0]["robot_returns"]))
    assert seen[-1]["robot_steps"] == model.num_timesteps


def test_a_plain_function_is_refused_as_a_callback():
    with pytest.raises(ValueError, match="BaseCallback"):
        MFLSTMDQN(CFG, n_worlds=4, seed=0).learn(4, callback=lambda info: None)


@pytest.mark.parametrize(
    "options",
    [
        dict(target="boltzmann", temperature=0.5),
        dict(prioritized_replay=False),
        dict(shared=False),
        dict(gradient_steps_per_episode=0.5, batch_size=4),
    ],
    ids=["boltzmann", "uniform-replay", "one-net-per-robot", "fewer-updates"],
)
def test_options_train_and_act(options):
    model = MFLSTMDQN(CFG, n_worlds=4, seed=0, learning_starts=4, **options)
    model.learn(24)
    actions, _ = model.predict(np.zeros((3, model.input_dim), dtype=np.float32))
    assert actions.shape == (3,) and ((0 <= actions) & (actions < 8)).all()


def test_one_net_per_robot_refuses_other_team_sizes():
    model = MFLSTMDQN(CFG, n_worlds=2, seed=0, shared=False)
    with pytest.raises(ValueError, match="whole teams of 3 robots"):
        model.predict(np.zeros((4, model.input_dim), dtype=np.float32))


def test_mean_action_of_the_whole_group_is_saved(tmp_path):
    model = MFLSTMDQN(CFG, n_worlds=2, seed=0, meanfield=MeanFieldConfig(include_self=True))
    model.learn(4)
    loaded = MFLSTMDQN.load(model.save(tmp_path / "m"))
    assert loaded.meanfield.include_self
    x = np.random.default_rng(1).random((3, model.input_dim)).astype(np.float32)
    np.testing.assert_array_equal(model.predict(x)[0], loaded.predict(x)[0])


def test_tensorboard_logs(tmp_path):
    model = MFLSTMDQN(CFG, n_worlds=4, seed=0, tensorboard_log=str(tmp_path), learning_starts=4)
    model.learn(16)
    assert any(tmp_path.rglob("events.out.tfevents*"))


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(target="softmax"), r"target must be one of \('max', 'boltzmann'\)"),
        (dict(gamma=1.5), r"gamma must be a number in \(0.0, 1.0\]"),
        (dict(batch_size=0), r"batch_size must be an integer ≥ 1"),
        (dict(exploration_final_eps=2.0), r"exploration_final_eps must be a number in \[0, 1\]"),
        (dict(n_worlds=0), r"n_worlds must be an integer ≥ 1"),
    ],
)
def test_bad_arguments(kwargs, message):
    with pytest.raises(ValueError, match=message):
        MFLSTMDQN(CFG, **kwargs)


def test_load_rejects_a_foreign_file(tmp_path):
    bad = tmp_path / "x.zip"
    bad.write_text("not a zip")
    with pytest.raises(ValueError, match="is not an MF-LSTM-DQN model"):
        MFLSTMDQN.load(bad)
