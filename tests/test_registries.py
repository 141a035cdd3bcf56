"""One home per concept: a method's name, look and kind live on its class, an input's in the input
table; every label, style, report note, spec check and command-line choice follows from them. A
throwaway method and a throwaway input are registered, and everything else sees them."""

import numpy as np
import pytest

from suite.env import EnvConfig, InfoSamplingEnv, world_batch
from suite.env.inputs import INPUTS, ObsMode, obs_modes, register_input, unregister_input
from suite.labels import (
    beyond_paper_methods,
    every_label,
    label_of,
    label_order,
    reference_label,
    style_of,
)
from suite.looks import Family, InputLook, Style
from suite.methods import METHODS, register
from suite.methods.ppo import PPOLearner
from suite.style import FALLBACK

TOY_INPUT = ObsMode(
    "toy",
    label="with a toy input",
    holds="+ patches and the 8 moves' one-step gains, for a test",
    note="saw a toy input registered by a test.",
    look=InputLook(1, (0, (2.0, 2.0)), "top"),
    patches=True,
    gains="plain",
)
TOY_FAMILY = Family("#123456", "#ABCDEF", "8")


@pytest.fixture
def toy():
    """A throwaway learner and a throwaway input, registered for one test."""
    register_input(TOY_INPUT)

    class ToyLearner(PPOLearner):
        name = "toy_learner"
        summary = "a throwaway learner registered by a test"
        display = "Toy-PPO"
        style = TOY_FAMILY
        beyond_paper = True

    register(ToyLearner)
    yield ToyLearner
    METHODS.pop("toy_learner", None)
    unregister_input("toy")


def test_labels_and_styles_follow_a_new_method_and_input(toy):
    label = label_of("toy_learner", "toy")
    assert label == "Toy-PPO (with a toy input)"
    assert style_of(label) == Style("#ABCDEF", "8", (0, (2.0, 2.0)), "top")
    assert style_of(label_of("toy_learner", "paper")) == Style("#123456", "8", "-", "full")
    # every other learner with the new input takes its look, none falls back
    mf = label_of("mf_lstm_dqn", "toy")
    assert style_of(mf).linestyle == (0, (2.0, 2.0)) and style_of(mf) not in FALLBACK
    names = every_label()
    assert label in names and mf in names
    assert len({style_of(n).key() for n in names}) == len(names)
    # checkpoints and variants keep their learner's look
    assert style_of(f"{label} after 50 episodes") == style_of(label)
    assert style_of(f"{label}, no mean action") == style_of(label)
    # inputs are reported in the table's order: the new one after the shipped ones
    order = label_order([label, reference_label(), label_of("toy_learner", "paper")])
    assert order == [label_of("toy_learner", "paper"), label, reference_label()]
    assert "toy_learner" in beyond_paper_methods()


def test_the_world_builds_a_new_input_from_its_blocks(toy):
    config = EnvConfig(height=6, width=6, n_robots=2, budget=3, obs_mode="toy")
    assert "toy" in obs_modes()
    env = InfoSamplingEnv(config)
    obs, _ = env.reset(seed=0)
    assert obs["robot_0"].shape == (TOY_INPUT.dim(config),) == (3 + 2 * 25 + 8,)
    gains = config.replace(obs_mode="gains")
    same, _ = InfoSamplingEnv(gains).reset(seed=0)
    np.testing.assert_array_equal(obs["robot_0"], same["robot_0"])  # the same blocks as gains
    batch = world_batch(config, 2)
    assert batch.reset([0, 1]).shape == (2, 2, TOY_INPUT.dim(config))


def test_the_report_note_names_every_input_and_method_that_reads_none(toy):
    from suite.study.report import input_note

    note = input_note(["paper", "toy"])
    assert "*(with a toy input)* saw a toy input registered by a test." in note
    assert "*(paper input)*" in note and "*(with uncertainty patches)*" not in note
    for cls in METHODS.values():
        if not cls.learns:
            assert cls.display in note


def test_command_line_choices_follow(toy):
    from suite.evaluate import build_parser as evaluate_parser
    from suite.train import build_parser as train_parser

    for parser in (evaluate_parser(), train_parser()):
        action = next(a for a in parser._actions if "--obs-mode" in a.option_strings)
        assert "toy" in action.choices and "a test" in action.help
        assert "toy_learner" in parser.epilog
        args = parser.parse_args(
            ["--method", "toy_learner", "--obs-mode", "toy", "--out", "x", "--episodes", "1"]
        )
        assert args.obs_mode == "toy"


def test_a_spec_can_name_the_new_method_and_input(toy, tmp_path):
    from suite.study.spec import expand, load_spec

    (tmp_path / "toy.toml").write_text(
        'kind = "evaluate"\ncheck = "comparison"\n[world]\nheight = 5\nwidth = 5\n'
        '[paper]\nmethods = ["toy_learner", "sspg"]\nobs_mode = ["toy"]\nrobots = [2]\n'
        "train_timesteps = 64\n"
    )
    cells = expand(load_spec("toy", tmp_path), quick=False)
    assert {(c["method"], c["world"]["obs_mode"]) for c in cells} == {
        ("toy_learner", "toy"),
        ("sspg", "toy"),
    }


def test_a_method_must_bring_its_own_look():
    class Copycat(PPOLearner):  # inherits PPO's display name and look
        name = "copycat"
        summary = "a method that forgot its own look"

    try:
        register(Copycat)
        assert Copycat.display == "copycat" and Copycat.style is None
        assert style_of("copycat") in FALLBACK
    finally:
        METHODS.pop("copycat", None)

    class Twin(PPOLearner):
        name = "twin"
        summary = "a method with another method's display name"
        display = "PPO"

    with pytest.raises(ValueError, match="display 'PPO' is 'ppo'"):
        register(Twin)
    assert "twin" not in METHODS and set(INPUTS) >= {"paper", "local"}


def test_every_kind_is_one_registered_class_whose_runner_runs_its_cells():
    """Each kind of study is a class in ``suite.study.kinds.KINDS``; its runner is the module
    ``suite.study.runners.RUNNERS`` names, with a ``run(cell)``; a kind without a name of its
    own is refused."""
    import importlib

    from suite.study.kinds import KINDS, Kind, kind_of, register_kind
    from suite.study.runners import RUNNERS

    assert list(KINDS) == list(RUNNERS)
    for name, kind in KINDS.items():
        assert kind.name == name and kind.runner == RUNNERS[name]
        assert callable(importlib.import_module(kind.runner).run)
    with pytest.raises(ValueError, match="kind must be one of"):
        kind_of("nowhere")
    with pytest.raises(ValueError, match="a kind needs a name of its own"):

        @register_kind
        class Again(Kind):
            name = "evaluate"
