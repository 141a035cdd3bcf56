"""Every bad input raises ValueError naming the field and what is allowed, before any work."""

import math

import numpy as np
import pytest

from suite.env import EnvConfig, InfoSamplingEnv

BAD_CONFIGS = {
    "height_zero": (dict(height=0), r"height must be an integer ≥ 1"),
    "height_float": (dict(height=4.5), r"height must be an integer"),
    "height_bool": (dict(height=True), r"height must be an integer"),
    "width_negative": (dict(width=-3), r"width must be an integer ≥ 1"),
    "width_str": (dict(width="9"), r"width must be an integer"),
    "robots_zero": (dict(n_robots=0), r"n_robots must be an integer in \[1, 360\]"),
    "robots_more_than_cells": (
        dict(height=3, width=3, n_robots=9),  # every cell a start: nothing left to earn
        r"n_robots must be an integer in \[1, 8\]",
    ),
    "one_cell": (dict(height=1, width=1, n_robots=1), r"at least 2 cells"),
    "lengthscale_huge": (dict(lengthscale=1e300), r"lengthscale must be a number in"),
    "lengthscale_tiny": (dict(lengthscale=1e-300), r"lengthscale must be a number in"),
    "variance_huge": (dict(variance=1e300), r"variance must be a number in"),
    "variance_tiny": (dict(variance=1e-300), r"variance must be a number in"),
    "budget_zero": (dict(budget=0), r"budget must be an integer ≥ 1"),
    "budget_float": (dict(budget=2.5), r"budget must be an integer ≥ 1"),
    "budget_and_pct": (dict(budget=3, budget_pct=40.0), r"give budget or budget_pct, not both"),
    "budget_pct_zero": (dict(budget_pct=0.0), r"budget_pct must be a finite number in \(0, 100\]"),
    "budget_pct_high": (
        dict(budget_pct=150.0),
        r"budget_pct must be a finite number in \(0, 100\]",
    ),
    "budget_pct_nan": (dict(budget_pct=math.nan), r"budget_pct must be a finite number"),
    "lengthscale_zero": (dict(lengthscale=0.0), r"lengthscale must be a number in \[0.001, 1000\]"),
    "lengthscale_nan": (
        dict(lengthscale=math.nan),
        r"lengthscale must be a number in \[0.001, 1000\]",
    ),
    "lengthscale_inf": (
        dict(lengthscale=math.inf),
        r"lengthscale must be a number in \[0.001, 1000\]",
    ),
    "variance_negative": (dict(variance=-1.0), r"variance must be a number in \[1e-06, 1e\+06\]"),
    "variance_nan": (dict(variance=math.nan), r"variance must be a number in \[1e-06, 1e\+06\]"),
    "nugget_zero": (dict(nugget=0.0), r"nugget must be a finite number in \(0, 1\]"),
    "nugget_high": (dict(nugget=2.0), r"nugget must be a finite number in \(0, 1\]"),
    "nugget_nan": (dict(nugget=math.nan), r"nugget must be a finite number"),
    "reward_unknown": (
        dict(reward="entropy"),
        r"reward must be one of \('mi_gain', 'eq4', 'diag'\)",
    ),
    "obs_mode_unknown": (
        dict(obs_mode="image"),
        r"obs_mode must be one of \('paper', 'local', 'global', 'gains', 'team_gains', 'chosen_gains'\)",
    ),
    "patch_radius_negative": (dict(patch_radius=-1), r"patch_radius must be an integer ≥ 0"),
    "start_seed_negative": (dict(start_seed=-2), r"start_seed must be an integer ≥ 0"),
    "starts_unknown": (dict(starts="corner"), r"starts must be one of \('random', 'fixed'\)"),
    "starts_not_a_list": (dict(starts=5), r"starts must be one of"),
    "starts_wrong_count": (
        dict(n_robots=2, starts=[(0, 0)]),
        r"starts must list exactly n_robots=2 cells",
    ),
    "starts_off_grid": (
        dict(n_robots=2, starts=[(0, 0), (19, 3)]),
        r"cell \(19, 3\) is off the grid; rows must be in \[0, 18\]",
    ),
    "starts_negative": (dict(n_robots=2, starts=[(0, 0), (-1, 3)]), r"off the grid"),
    "starts_duplicated": (
        dict(n_robots=2, starts=[(4, 4), (4, 4)]),
        r"robots must start on distinct cells",
    ),
    "starts_not_pairs": (
        dict(n_robots=2, starts=[(4, 4), (1, 2, 3)]),
        r"each cell must be an integer pair",
    ),
    "starts_float_cell": (
        dict(n_robots=2, starts=[(4, 4), (1.5, 2)]),
        r"each cell must be an integer pair",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_CONFIGS))
def test_bad_config_raises_naming_field(case):
    kwargs, message = BAD_CONFIGS[case]
    with pytest.raises(ValueError, match=message):
        EnvConfig(**kwargs)


def test_numpy_integers_and_floats_are_accepted():
    cfg = EnvConfig(
        height=np.int64(5), width=np.int32(4), n_robots=np.int64(2), lengthscale=np.float32(1.5)
    )
    assert type(cfg.height) is int and type(cfg.lengthscale) is float
    assert EnvConfig.from_dict(cfg.to_dict()) == cfg


@pytest.fixture
def env():
    e = InfoSamplingEnv(EnvConfig(height=5, width=5, n_robots=2, budget=3))
    e.reset(seed=0)
    return e


def test_step_missing_action(env):
    with pytest.raises(ValueError, match=r"missing \['robot_1'\], extra \[\]"):
        env.step({"robot_0": 1})


def test_step_extra_action(env):
    with pytest.raises(ValueError, match=r"missing \[\], extra \['robot_7'\]"):
        env.step({"robot_0": 1, "robot_1": 2, "robot_7": 0})


@pytest.mark.parametrize("action", [8, -1, 2.0, "N", None, np.array([1, 2]), True])
def test_step_out_of_range_action(env, action):
    with pytest.raises(ValueError, match=r"actions\['robot_1'\] must be an integer in \[0, 7\]"):
        env.step({"robot_0": 1, "robot_1": action})


def test_step_not_a_mapping(env):
    with pytest.raises(ValueError, match=r"actions must be a dict"):
        env.step([1, 2])


def test_bad_action_changes_nothing(env):
    before = env.visited_mask().copy()
    with pytest.raises(ValueError):
        env.step({"robot_0": 1, "robot_1": 9})
    np.testing.assert_array_equal(env.visited_mask(), before)
    assert env.timestep == 0


def test_bad_render_mode():
    with pytest.raises(ValueError, match=r"render_mode must be None or 'rgb_array'"):
        InfoSamplingEnv(EnvConfig(), render_mode="human")


@pytest.mark.parametrize(
    "method, key, value, message",
    [
        ("dqn", "batch_size", True, "batch_size must be an integer ≥ 1, got True"),
        ("dqn", "learning_starts", -1, "learning_starts must be an integer ≥ 0, got -1"),
        ("ppo", "gamma", 1.5, "gamma must be a number in [0, 1], got 1.5"),
        ("ppo", "learning_rate", float("nan"), "learning_rate must be a number, got nan"),
        ("ppo", "learning_rate", 0, "learning_rate must be a number > 0, got 0"),
        ("ppo", "ent_coef", -0.1, "ent_coef must be a number ≥ 0, got -0.1"),
        ("ppo", "policy_kwargs", 3, "policy_kwargs must be a table, got 3"),
        ("mf_lstm_dqn", "target", 3, "target must be a string, got 3"),
        ("mf_lstm_dqn", "shared", 1, "shared must be true or false, got 1"),
    ],
)
def test_a_learner_option_is_checked_by_its_pydantic_model(method, key, value, message):
    """A learner's options are a pydantic model typed by their defaults (``options_model``);
    a refusal names the option, what it must be and what it was, in one line."""
    from pydantic import BaseModel

    from suite.study.spec import _check_options, options_model

    assert issubclass(options_model(method), BaseModel)
    with pytest.raises(ValueError) as caught:
        _check_options("mine.toml: [hyperparameters.X]", method, {key: value})
    assert str(caught.value) == f"mine.toml: [hyperparameters.X] {message}"
    _check_options("mine.toml", "dqn", {"gradient_steps": -1})  # SB3's "as many as env steps"


def test_a_scale_gives_only_the_keys_its_kind_reads(tmp_path):
    """Each kind's typed settings are the sweep keys it reads (``Kind.keys``): a convergence
    study that names methods is refused, naming the key and the keys it reads; each shipped
    spec gives only its kind's keys."""
    from suite.study.kinds import KINDS
    from suite.study.spec import available_studies, load_spec

    body = 'kind = "convergence"\ncheck = "convergence"\n[quick]\nseeds = 1\ntrain_episodes = 2\n'
    (tmp_path / "mine.toml").write_text(body)
    assert load_spec("mine", tmp_path).scale(True).train_episodes == 2
    (tmp_path / "mine.toml").write_text(body + 'methods = ["rw"]\n')
    with pytest.raises(ValueError) as caught:
        load_spec("mine", tmp_path)
    said = str(caught.value)
    assert said.startswith("mine.toml: [quick] has keys ['methods'] that a convergence study")
    assert "'train_episodes'" in said and "'warmup_episodes'" not in said
    for name in available_studies():
        load_spec(name)  # every shipped spec keeps to its kind
    assert "warmup_episodes" in KINDS["scaling"].keys - KINDS["evaluate"].keys
