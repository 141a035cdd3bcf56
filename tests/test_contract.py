"""One learner contract: a training budget every learner accepts, SB3 callbacks for every learner,
one TensorBoard tag for the team return, checkpoints, reset_num_timesteps, provenance."""

import dataclasses
import json
import sys

import numpy as np
import pytest

from suite.env import EnvConfig
from suite.methods import METHODS, Budget
from suite.methods.callbacks import TEAM_RETURN_TAG, EpisodeLog
from suite.methods.mf_lstm_dqn import MFLSTMDQN, Hyperparameters

LEARNERS = sorted(name for name, cls in METHODS.items() if cls.learns)
TINY = EnvConfig(height=5, width=5, n_robots=2, budget=3, starts="fixed")  # 6 robot-steps/episode


def tiny(name):
    """TINY, with the first input the learner trains on where it takes only some."""
    modes = METHODS[name].obs_modes
    return TINY if modes is None else TINY.replace(obs_mode=modes[0])


def test_budget_converts_between_robot_steps_and_episodes():
    assert Budget.of(40).to_robot_steps(TINY) == 40
    assert Budget.of(40).to_episodes(TINY) == 7  # ⌈40 / 6⌉
    assert Budget.of({"episodes": 5}).to_robot_steps(TINY) == 30
    assert Budget.of({"timesteps": 12}) == Budget(robot_steps=12)
    assert Budget(episodes=5).to_robot_steps(TINY, 2) == 12
    assert Budget(episodes=5).to_dict() == {"episodes": 5}
    for bad in (0, -3, 2.5, True, {"episodes": 1, "timesteps": 6}, {}):
        with pytest.raises(ValueError, match="budget"):
            Budget.of(bad)
    with pytest.raises(ValueError, match="exactly one"):
        Budget(robot_steps=3, episodes=2)


@pytest.mark.parametrize("name", LEARNERS)
def test_every_learner_takes_either_budget_and_reports_each_team_episode(name):
    log = EpisodeLog()
    learner = METHODS[name].train(tiny(name), Budget(episodes=20), seed=0, callback=log)
    episodes = log.episodes
    # learners train whole rollouts: at least the budget, every team episode recorded once
    assert len(episodes) >= 20
    assert learner.info["timesteps"] >= 20 * 6 and learner.info["budget"] == {"episodes": 20}
    for record in episodes:
        assert len(record["robot_returns"]) == 2
        assert record["team_return"] == pytest.approx(sum(record["robot_returns"]), abs=1e-5)
    assert [r["episode"] for r in episodes] == list(range(1, len(episodes) + 1))
    steps = [r["robot_steps"] for r in episodes]
    assert steps == sorted(steps) and steps[-1] <= learner.info["timesteps"]
    # the same learner with a robot-step budget
    other = METHODS[name].train(tiny(name), 60, seed=0)
    assert other.info["budget"] == {"robot_steps": 60} and other.info["timesteps"] >= 60


@pytest.mark.parametrize("name", LEARNERS)
def test_every_learner_logs_the_team_return_under_one_tensorboard_tag(name, tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    METHODS[name].train(tiny(name), Budget(episodes=200), seed=0, out_dir=tmp_path)
    events = list((tmp_path / "tensorboard").rglob("events.out.tfevents.*"))
    assert events, "no TensorBoard event file"
    tags = set()
    for event in events:
        acc = EventAccumulator(str(event))
        acc.Reload()
        tags |= set(acc.Tags()["scalars"])
        if TEAM_RETURN_TAG in acc.Tags()["scalars"]:
            values = [s.value for s in acc.Scalars(TEAM_RETURN_TAG)]
            assert all(np.isfinite(values)) and max(values) > 0
    assert TEAM_RETURN_TAG in tags, f"{name} logs {sorted(tags)}"


@pytest.mark.parametrize("name", LEARNERS)
def test_checkpoints_keep_the_policy_of_that_point(name):
    # 1,800 robot-steps: past every learner's first update (DQN's learning_starts is 500)
    learner = METHODS[name].train(tiny(name), Budget(episodes=300), seed=0, checkpoints=[8])
    early = learner.at_checkpoint(8)
    weights = [p.detach().numpy().copy() for p in _net(learner).parameters()]
    early_weights = [p.detach().numpy() for p in _net(early).parameters()]
    assert any(not np.allclose(a, b) for a, b in zip(weights, early_weights))
    # the trained learner is untouched by making the early one
    assert all(
        np.array_equal(a, p.detach().numpy()) for a, p in zip(weights, _net(learner).parameters())
    )
    with pytest.raises(ValueError, match="no policy kept|no network kept"):
        learner.at_checkpoint(9)
    with pytest.raises(ValueError, match="checkpoints must lie in"):
        METHODS[name].train(tiny(name), Budget(episodes=4), seed=0, checkpoints=[5])


def _net(learner):
    model = learner.model
    return model.q_net if isinstance(model, MFLSTMDQN) else model.policy


def test_mf_lstm_dqn_reset_num_timesteps_as_sb3():
    cfg = TINY
    hp = Hyperparameters(exploration_fraction=1.0, learning_starts=1)
    fresh = EpisodeLog()
    model = MFLSTMDQN(cfg, hp, n_worlds=2, seed=0)
    model.learn(10)
    model.learn(10, callback=fresh)  # reset (the default): counters and ε start again
    assert model.num_episodes == 10 and fresh.episodes[0]["episode"] == 1
    assert fresh.episodes[0]["epsilon"] == pytest.approx(1.0)
    more = EpisodeLog()
    model = MFLSTMDQN(cfg, hp, n_worlds=2, seed=0)
    model.learn(10)
    model.learn(10, callback=more, reset_num_timesteps=False)  # continue, as SB3 does
    assert model.num_episodes == 20 and more.episodes[0]["episode"] == 11
    # the schedule now runs over all 20 episodes: ε continues from halfway, not from 1
    eps = [r["epsilon"] for r in more.episodes]
    assert eps[0] == pytest.approx(1.0 - 0.95 * 10 / 20) and eps == sorted(eps, reverse=True)


def test_mf_lstm_dqn_hyperparameters_live_in_one_dataclass():
    defaults = Hyperparameters()
    assert METHODS["mf_lstm_dqn"].hyperparameters == {
        k: getattr(defaults, k) for k in METHODS["mf_lstm_dqn"].hyperparameters
    }
    model = MFLSTMDQN(TINY, learning_starts=3)  # SB3-style keyword overrides
    assert model.hyperparameters.learning_starts == 3 and model.params["learning_starts"] == 3
    with pytest.raises(ValueError, match="not options of MF-LSTM-DQN"):
        MFLSTMDQN(TINY, learning_rat=1e-3)
    with pytest.raises(ValueError, match="gamma must be"):
        Hyperparameters(gamma=1.5)
    with pytest.raises(dataclasses.FrozenInstanceError):
        defaults.gamma = 0.5  # type: ignore[misc]


@pytest.mark.parametrize("name", ["ppo", "mf_lstm_dqn"])
def test_config_json_records_provenance(name, tmp_path, monkeypatch):
    monkeypatch.setattr(sys, "argv", ["suite.train", "--method", name])
    METHODS[name].train(tiny(name), Budget(episodes=4), seed=0, out_dir=tmp_path)
    info = json.loads((tmp_path / "config.json").read_text())
    prov = info["provenance"]
    assert prov["command"] == ["suite.train", "--method", name]
    assert prov["wall_seconds"] > 0 and prov["started"].endswith("+00:00")
    assert {"python", "mfis-suite", "torch", "stable-baselines3"} <= set(prov["versions"])
    assert len(prov["git_commit"]) == 40 or prov["git_commit"].startswith("unknown")
    assert prov["git_dirty"] in (True, False, None)


def test_mf_lstm_dqn_used_directly_logs_the_team_return_and_takes_stock_sb3_callbacks(tmp_path):
    from stable_baselines3.common.callbacks import StopTrainingOnMaxEpisodes
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    model = MFLSTMDQN(TINY, n_worlds=2, seed=0, tensorboard_log=str(tmp_path))
    model.learn(40, callback=StopTrainingOnMaxEpisodes(10))
    assert 10 <= model.num_episodes <= 11  # stops after the round that reached 10 episodes
    tags = set()
    for event in tmp_path.rglob("events.out.tfevents.*"):
        acc = EventAccumulator(str(event))
        acc.Reload()
        tags |= set(acc.Tags()["scalars"])
    assert TEAM_RETURN_TAG in tags


def test_mf_lstm_dqn_reset_starts_a_new_run_of_checkpoints_and_best_episode():
    model = MFLSTMDQN(TINY, n_worlds=2, seed=0)
    model.learn(10, checkpoints=[8])
    assert 8 in model.checkpoints and model.best_episode is not None
    model.learn(4)  # reset_num_timesteps=True: a new run
    assert model.checkpoints == {} and model.best_episode["episode"] <= 4


@pytest.mark.parametrize("name", ["ppo", "mf_lstm_dqn"])
def test_a_checkpoint_acts_as_the_learner_it_came_from(name):
    learner = METHODS[name].train(tiny(name), Budget(episodes=40), seed=0, checkpoints=[8])
    learner.deterministic = False
    assert learner.at_checkpoint(8).deterministic is False


@pytest.mark.parametrize("name", LEARNERS)
def test_the_phase_timer_splits_every_learners_time_into_collection_and_updates(name):
    from suite.methods.callbacks import PhaseTimer

    timer = PhaseTimer()
    METHODS[name].train(tiny(name), Budget(episodes=300), seed=0, callback=timer)
    assert timer.collect_seconds > 0 and timer.update_seconds > 0
    assert timer.collect_seconds + timer.update_seconds == pytest.approx(timer.learn_seconds)
