"""Every learner from the registry: save/load, n→m robots, determinism, and that it learns."""

import json

import numpy as np
import pandas as pd
import pytest

from suite.env import EnvConfig, InfoSamplingEnv
from suite.evaluate import evaluate
from suite.evaluate import main as evaluate_main
from suite.methods import METHODS
from suite.train import main as train_main

LEARNERS = sorted(name for name, cls in METHODS.items() if cls.learns)
SMALL = EnvConfig(height=5, width=5, n_robots=2, budget=4, starts="fixed")

# The learning world: 6×6, 2 robots, 8 moves each, fixed starts (start_seed 0). Over 10 evaluation
# episodes RW reaches 2.66 nats and SSPG 10.35. LEARNING[name] = (world, robot-steps, baseline,
# factor): the trained team objective must reach factor × the baseline's on the same world and
# seeds. The trained objectives measured over training seeds 0, 1, 2 are in each comment.
LEARN_WORLD = EnvConfig(height=6, width=6, n_robots=2, budget=8, starts="fixed")
LEARNING = {
    "dqn": (LEARN_WORLD, 15_000, "rw", 2.0),  # 8.59, 8.59, 9.05
    # 12,000 robot-steps gave 3.87, 4.83, 6.10
    "ppo": (LEARN_WORLD, 25_000, "rw", 2.0),  # 8.71, 7.79, 8.27
    "qrdqn": (LEARN_WORLD, 15_000, "rw", 2.0),  # 9.48, 7.09, 8.14
    "recurrent_ppo": (LEARN_WORLD, 30_000, "rw", 2.0),  # 7.57, 8.59, 9.49
    # the paper's learner against SSPG (10.61 over 3 episodes): 600 episodes of local observations
    # gave 9.85, 11.60, 10.99 (0.93–1.09 × SSPG); with the paper's observations 6.68, 7.12, 7.04
    "mf_lstm_dqn": (LEARN_WORLD.replace(obs_mode="local"), 600 * 16, "sspg", 0.8),
    # cloning 64 rollout episodes, then 512 robot-steps of PPO, with random starts and the local
    # patches: 9.05, 8.88, 9.20 against SSPG's 9.66 (0.92-0.95×); the expert (rollout) makes 10.73
    "ppo_imitation": (
        LEARN_WORLD.replace(obs_mode="local", starts="random"),
        512,
        "sspg",
        0.85,
    ),
    # on team_gains, untrained (SSPG up to the float ties its MLP breaks) it gave 9.61, 9.92, 9.60
    # against SSPG's 9.66; 8,000 robot-steps gave 10.14, 9.90, 9.86 (seeds 0–2): above SSPG
    "ppo_residual": (
        LEARN_WORLD.replace(obs_mode="team_gains", starts="random"),
        8000,
        "sspg",
        1.0,
    ),
    # from a policy that starts near uniform (gain_scale 0.01: the gains barely in its logits;
    # untrained 2.35, 0.29, 1.85), POMO's shared baseline over the 8 symmetric images alone
    # trains it past SSPG (10.35 nats): 10,000 robot-steps gave 8.70, 9.85, 10.26 and 25,000
    # gave 10.99, 10.82, 10.82 (seeds 0–2)
    "pomo_residual": (LEARN_WORLD.replace(obs_mode="team_gains"), 25_000, "sspg", 1.0),
    # policy iteration over the full-horizon rollout passes the rollout planner it starts as
    # (11.25 nats; SSPG 10.35): 512 robot-steps (3 rounds of 16 episodes) gave 11.60, 11.25,
    # 11.60 (seeds 0–2); with the default 2-timestep completions 9.62, 11.35, 11.35
    "distilled_rollout": (LEARN_WORLD.replace(obs_mode="team_gains"), 512, "rollout", 1.0),
    # the same decoded robot by robot (with 2 robots only robot 1 sees a chosen move) and fitted
    # on the 8 symmetric images of every state, its defaults (2-timestep completions): 11.35,
    # 11.35, 11.35 (seeds 0–2), past the rollout planner it starts as (11.25); with full
    # completions 11.25, 11.25, 11.25
    "sequential_distilled": (LEARN_WORLD.replace(obs_mode="chosen_gains"), 512, "rollout", 1.0),
    # the rollout of that trained policy (to the episode's end): 11.35, 11.60, 11.60
    "learned_rollout": (LEARN_WORLD.replace(obs_mode="chosen_gains"), 512, "rollout", 1.0),
}
#: options a learning test trains with, where they differ from the learner's defaults
LEARNING_OPTIONS = {
    "pomo_residual": {"gain_scale": 0.01},
    "distilled_rollout": {"horizon": None},
}


def world_for(name: str, config: EnvConfig) -> EnvConfig:
    """``config``, with the first input the learner trains on where it takes only some."""
    modes = METHODS[name].obs_modes
    return config if modes is None else config.replace(obs_mode=modes[0])


def _objective(rows: pd.DataFrame) -> float:
    return float(rows.groupby("episode")["objective"].first().mean())


def test_every_learner_has_a_learning_test():
    assert set(LEARNERS) <= set(LEARNING), "add the new learner to LEARNING with a measured budget"


@pytest.mark.parametrize("name", LEARNERS)
def test_save_load_round_trip_and_other_team_sizes(name, tmp_path):
    small = world_for(name, SMALL)
    learner = METHODS[name].train(small, 400, seed=0, out_dir=tmp_path)
    assert (tmp_path / "model.zip").is_file()
    info = json.loads((tmp_path / "config.json").read_text())
    assert info["method"] == name and info["world"]["n_robots"] == 2
    loaded = METHODS[name].load(tmp_path / "model.zip", small)
    a = evaluate(small, learner, episodes=2, seed=0)
    b = evaluate(small, loaded, episodes=2, seed=0)
    assert a["path"].tolist() == b["path"].tolist()
    # the mean-action feature has a fixed size: a model trained with 2 robots acts for 4
    four = small.replace(n_robots=4, starts="random")
    rows = evaluate(four, METHODS[name].load(tmp_path / "model.zip", four), episodes=2, seed=1)
    assert len(rows) == 2 * 4 and np.isfinite(rows["objective"]).all()
    other = "local" if small.obs_mode != "local" else "paper"
    with pytest.raises(ValueError, match=f"was trained with obs_mode='{small.obs_mode}'"):
        METHODS[name].load(tmp_path / "model.zip", small.replace(obs_mode=other))


@pytest.mark.parametrize("name", LEARNERS)
def test_determinism_same_seed_identical_rows(name):
    small = world_for(name, SMALL)
    rows = [evaluate(small, METHODS[name].train(small, 600, seed=3), 3, seed=5) for _ in range(2)]
    cols = [c for c in rows[0].columns if c != "episode_seconds"]
    assert rows[0][cols].equals(rows[1][cols])


@pytest.mark.slow
@pytest.mark.parametrize("name", LEARNERS)
def test_learns_by_the_measured_margin(name):
    world, timesteps, baseline, factor = LEARNING[name]
    options = LEARNING_OPTIONS.get(name)
    learner = METHODS[name].train(world, timesteps, seed=0, hyperparameters=options)
    learned = _objective(evaluate(world, learner, episodes=10, seed=0))
    reference = _objective(evaluate(world, baseline, episodes=10, seed=0))
    if baseline == "rw":
        assert reference == pytest.approx(2.66, abs=0.01)  # the calibration this test was sized on
    assert learned >= factor * reference, (
        f"{name}: {learned:.2f} nats after {timesteps} robot-steps; {baseline}: {reference:.2f}"
    )


def test_train_and_evaluate_cli(tmp_path, capsys):
    out = tmp_path / "run"
    code = train_main(
        [
            "--method",
            "dqn",
            "--height",
            "5",
            "--width",
            "5",
            "--robots",
            "2",
            "--budget",
            "4",
            "--episodes",
            "20",
            "--seed",
            "1",
            "--out",
            str(out),
            "--no-progress",
        ]
    )
    assert code == 0
    assert "160 robot-steps" in capsys.readouterr().out  # 20 episodes × 2 robots × 4 moves
    assert any((out / "tensorboard").rglob("events.out.tfevents*"))
    rows_path = tmp_path / "rows.csv"
    evaluate_main(
        [
            "--method",
            "dqn",
            "--model",
            str(out / "model.zip"),
            "--height",
            "5",
            "--width",
            "5",
            "--robots",
            "3",
            "--budget",
            "4",
            "--episodes",
            "2",
            "--out",
            str(rows_path),
            "--no-progress",
        ]
    )
    rows = pd.read_csv(rows_path)
    assert len(rows) == 6 and set(rows["method"]) == {"dqn"}


@pytest.mark.parametrize(
    "args, message",
    [
        (["--method", "rw", "--timesteps", "10"], r"method must be a learning method"),
        (["--method", "ppo", "--timesteps", "0"], r"timesteps must be an integer ≥ 1"),
        (["--method", "ppo", "--timesteps", "5", "--episodes", "3"], r"not allowed with argument"),
        (
            ["--method", "ppo", "--timesteps", "5", "--radius", "-2"],
            r"radius must be None or a finite number ≥ 0",
        ),
        (
            ["--method", "ppo", "--timesteps", "5", "--lengthscale", "0"],
            r"lengthscale must be a number in \[0.001, 1000\]",
        ),
    ],
)
def test_train_cli_rejects_bad_input(tmp_path, capsys, args, message):
    out = tmp_path / "run"
    with pytest.raises(SystemExit) as exit_info:
        train_main(args + ["--out", str(out)])
    assert exit_info.value.code == 2
    import re

    assert re.search(message, capsys.readouterr().err)
    assert not out.exists()


def test_learner_cannot_act_untrained():
    with pytest.raises(ValueError, match="learns: train it or load it"):
        METHODS["ppo"](SMALL)
    env = InfoSamplingEnv(SMALL)
    env.reset(seed=0)


def test_recurrent_ppo_sequence_path_matches_sb3_contrib_loop():
    """The LSTM over a whole training sequence (episodes starting at most at its first step) gives
    sb3-contrib's step-by-step loop's outputs, final states and gradients, on many random cases;
    a sequence with an episode start inside it takes the loop itself."""
    import torch as th
    from sb3_contrib.common.recurrent.policies import RecurrentActorCriticPolicy as Loop

    from suite.methods.recurrent_ppo import SequenceLstmPolicy as Fast

    gen = th.Generator().manual_seed(0)
    for case in range(60):
        n_seq, length = (
            int(th.randint(1, 9, (1,), generator=gen)),
            int(th.randint(1, 30, (1,), generator=gen)),
        )
        lstm = th.nn.LSTM(5, 7)
        feats = th.randn(n_seq * length, 5, generator=gen, requires_grad=True)
        states = (th.randn(1, n_seq, 7, generator=gen), th.randn(1, n_seq, 7, generator=gen))
        starts = th.zeros(n_seq, length)
        starts[:, 0] = (th.rand(n_seq, generator=gen) < 0.5).float()
        if case % 5 == 0 and length > 2:
            starts[0, length // 2] = 1.0  # an episode starting mid-sequence
        results = []
        for policy in (Loop, Fast):
            out, (h, c) = policy._process_sequence(feats, states, starts.reshape(-1), lstm)
            loss = out.square().sum() + h.sum() + c.square().sum()
            results.append([out, h, c, *th.autograd.grad(loss, [feats, *lstm.parameters()])])
        for a, b in zip(*results):
            assert a.shape == b.shape
            th.testing.assert_close(a, b, rtol=1e-4, atol=1e-5)


def test_imitation_demonstrations_hold_the_experts_episodes_and_returns():
    from suite.evaluate import run_episode
    from suite.methods import make
    from suite.methods.imitation import demonstrations
    from suite.vecenv import MeanFieldVecEnv

    cfg = EnvConfig(height=6, width=5, n_robots=3, budget=5, starts="random", obs_mode="local")
    venv = MeanFieldVecEnv(cfg, n_worlds=2)
    venv.seed(3)
    demos = demonstrations(venv, "sspg", episodes=3, gamma=1.0)  # rounded up to 2 batches of 2
    steps = 2 * 2 * cfg.budget_moves * cfg.n_robots
    assert demos["obs"].shape == (steps, venv.observation_space.shape[0])
    assert demos["actions"].shape == demos["returns"].shape == (steps,)
    assert len(demos["team_returns"]) == 4
    # with γ = 1 the robots' returns at each episode's first step add up to the team's return
    first = demos["returns"].reshape(2, cfg.budget_moves, 2, cfg.n_robots)[:, 0]
    np.testing.assert_allclose(first.sum(axis=2).ravel(), demos["team_returns"], rtol=1e-5)
    # the expert is deterministic SSPG: its team return is SSPG's (tie_break="first") from the
    # same starts, replayed in an env
    cells = demos["obs"].reshape(2, cfg.budget_moves, 2, cfg.n_robots, -1)[:, 0, :, :, :2]
    scale = np.array([cfg.height - 1, cfg.width - 1])

    for batch in range(2):
        for world in range(2):
            starts = [tuple(int(x) for x in np.rint(c * scale)) for c in cells[batch, world]]
            replay = cfg.replace(starts=starts)
            want = run_episode(InfoSamplingEnv(replay), make("sspg", replay, tie_break="first"), 0)
            got = demos["team_returns"][batch * 2 + world]
            assert got == pytest.approx(want["team_return"], abs=1e-6)


@pytest.mark.parametrize("obs_mode", ["team_gains", "gains"])
def test_ppo_residual_starts_greedy_on_its_gains_and_trains_on_them_only(obs_mode):
    from suite.env.config import MOVES
    from suite.env.rules import observation_dim

    world = LEARN_WORLD.replace(obs_mode=obs_mode, starts="random")
    learner = METHODS["ppo_residual"].train(world, 64, seed=0, checkpoints=[1])
    untrained = learner.at_checkpoint(1).model.policy
    env = InfoSamplingEnv(world)
    obs, _ = env.reset(seed=4)
    start = observation_dim(world) - len(MOVES)
    policy = METHODS["ppo_residual"](world, model=learner.at_checkpoint(1).model)
    policy.reset(env, np.random.default_rng(0))
    moved = 0
    while env.agents:
        gains = np.stack([obs[a][start : start + len(MOVES)] for a in env.possible_agents])
        actions = policy.act(env, obs)
        best = gains.max(axis=1, keepdims=True)
        for i, a in enumerate(env.possible_agents):  # its move is one of largest gain
            assert gains[i, actions[a]] >= best[i, 0] - 1e-3, (gains[i], actions[a])
        moved += 1
        obs, *_ = env.step(actions)
    assert moved == world.budget_moves
    head = untrained.action_net.weight.detach()
    np.testing.assert_allclose(head[:, -len(MOVES) :].numpy(), 100.0 * np.eye(8), atol=0.05)
    with pytest.raises(
        ValueError, match=r"trains on obs_mode in \['team_gains', 'gains'\], got obs_mode='local'"
    ):
        METHODS["ppo_residual"].train(world.replace(obs_mode="local"), 64, seed=0)
    with pytest.raises(ValueError, match="gain_scale must be a number > 0, got 0"):
        METHODS["ppo_residual"].train(world, 64, seed=0, hyperparameters={"gain_scale": 0})


def test_dagger_plays_the_policys_moves_and_labels_them_with_the_experts():
    from suite.methods import make
    from suite.methods.imitation import relabelled
    from suite.vecenv import MeanFieldVecEnv

    class Cycle:  # a policy that plays move (t + robot) mod 8: nothing like the expert
        t = 0

        def predict(self, obs, deterministic=True):
            moves = (self.t + np.arange(len(obs))) % 8
            self.t += 1
            return moves, None

    cfg = EnvConfig(height=6, width=5, n_robots=3, budget=5, starts="random", obs_mode="local")
    venv = MeanFieldVecEnv(cfg, n_worlds=2)
    venv.seed(5)
    data = relabelled(venv, Cycle(), "sspg", episodes=2, gamma=1.0)
    t_max, n = cfg.budget_moves, cfg.n_robots
    labels = data["actions"].reshape(t_max, 2, n)
    cells = data["obs"].reshape(t_max, 2, n, -1)[0, :, :, :2]
    scale = np.array([cfg.height - 1, cfg.width - 1])
    disagree = 0
    for world in range(2):
        starts = [tuple(int(x) for x in np.rint(c * scale)) for c in cells[world]]
        env = InfoSamplingEnv(cfg.replace(starts=starts))
        env.reset(seed=0)
        expert = make("rollout", env.config, width=1)
        expert.reset(env, np.random.default_rng(0))
        for t in range(t_max):
            # the label is the expert's move in the state the policy's moves led to
            want = expert.act(env, {})
            assert [want[a] for a in env.possible_agents] == labels[t, world].tolist()
            played = (t + np.arange(world * n, (world + 1) * n)) % 8
            disagree += int((played != labels[t, world]).sum())
            env.step(dict(zip(env.possible_agents, played.tolist())))
        assert data["team_returns"][world] == pytest.approx(env.returns.sum(), abs=1e-6)
    assert disagree > 0  # the episodes are the policy's, not the expert's


def test_dagger_rounds_add_the_policys_own_states():
    learner = METHODS["ppo_imitation"].train(
        SMALL,
        64,
        seed=0,
        hyperparameters={
            "imitation": {
                "expert": "sspg",
                "episodes": 4,
                "epochs": 2,
                "dagger_rounds": 2,
                "dagger_episodes": 4,
            }
        },
    )
    info = learner.info["imitation"]
    per_episode = SMALL.budget_moves * SMALL.n_robots
    assert info["dagger_rounds"] == 2 and len(info["team_return_by_round"]) == 2
    assert info["episodes"] == 12 and info["robot_steps"] == 12 * per_episode


def test_imitation_options_are_checked_before_any_work():
    for bad, match in [
        ({"expert": "oracle"}, r"expert must be one of \['rollout', 'sspg'\]"),
        ({"episodes": 0}, "imitation: episodes must be an integer ≥ 1"),
        ({"epoch": 3}, r"imitation: unknown options \['epoch'\]"),
        ({"dagger_rounds": -1}, "imitation: dagger_rounds must be an integer ≥ 0"),
        ({"dagger_episodes": 0}, "imitation: dagger_episodes must be an integer ≥ 1"),
    ]:
        with pytest.raises(ValueError, match=match):
            METHODS["ppo_imitation"].train(SMALL, 100, seed=0, hyperparameters={"imitation": bad})
