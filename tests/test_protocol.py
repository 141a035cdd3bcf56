"""The paper's protocol (issue 30): the learner's best training episode as its final solution,
set against the same best-of-N selection for the baselines, on the same start sets in the same
order; its check tested both ways on rows where the answer is known."""

import numpy as np
import pandas as pd
import pytest

from suite.env import EnvConfig, InfoSamplingEnv
from suite.methods import make
from suite.methods.mf_lstm_dqn import MFLSTMDQN
from suite.seeding import training_episode_seeds
from suite.study.cells import run_cell
from suite.study.checks.protocol import claims, figures, seed_values
from suite.study.runners.protocol import exploration_schedule
from suite.study.spec import load_spec

SMALL = EnvConfig(height=6, width=6, n_robots=3, budget=5, lengthscale=1.0, starts="random")


def test_training_episode_k_starts_where_the_baselines_episode_k_starts():
    model = MFLSTMDQN(SMALL, n_worlds=4, learning_starts=2, seed=7)
    model.learn(10)
    best = model.best_episode
    k = best["episode"] - 1
    env = InfoSamplingEnv(SMALL)
    env.reset(seed=training_episode_seeds(7, 10)[k])
    assert [list(c) for c in env.start_cells] == best["start_cells"]
    # a longer run extends the list: episode k's seed does not depend on the run's length
    assert training_episode_seeds(7, 10) == training_episode_seeds(7, 30)[:10]


def test_sspg_explores_among_admissible_moves_with_probability_epsilon():
    config = SMALL.replace(starts=[(0, 0), (0, 5), (5, 5)])
    env = InfoSamplingEnv(config)
    greedy, explorer = make("sspg", config), make("sspg", config, epsilon=1.0)
    obs, _ = env.reset(seed=0)
    greedy.reset(env, np.random.default_rng(0))
    explorer.reset(env, np.random.default_rng(0))
    moves = {tuple(explorer.act(env, obs).values()) for _ in range(40)}
    assert len(moves) > 1  # random, not SSPG's one move
    for action in moves:  # N, NE, E, SE, S, SW, W, NW: only the on-grid ones
        assert action[0] in (2, 3, 4) and action[1] in (4, 5, 6) and action[2] in (0, 6, 7)
    assert make("sspg", config, epsilon=0.0).act(env, obs) == greedy.act(env, obs)
    with pytest.raises(ValueError, match="epsilon must be a number in \\[0, 1\\]"):
        make("sspg", config, epsilon=1.5)


def test_the_baselines_explore_on_the_learners_schedule():
    hyper = {"exploration_initial_eps": 1.0, "exploration_final_eps": 0.05}
    eps = exploration_schedule({**hyper, "exploration_fraction": 0.5}, 10)
    assert eps[0] == 1.0 and eps[5:] == pytest.approx([0.05] * 5)
    assert eps[1] == pytest.approx(1.0 - 0.95 * 0.2)


def _rows(final, sspg_mean, sspg_best, seeds=5, robots=(3, 5)):
    """Protocol rows whose per-seed values are known: the learner's best training episode
    ``final``, SSPG's evaluation mean ``sspg_mean`` and best training episode ``sspg_best``."""
    rng = np.random.default_rng(0)
    out = []
    for n in robots:
        for seed in range(seeds):
            noise = rng.normal(0, 0.1)
            base = {"seed": seed, "n_robots": n, "budget_pct": 40.0, "budget_moves": 10}
            base |= {"start_rule": "fixed", "obs_mode": "paper"}
            for method, top in (("mf_lstm_dqn", final), ("sspg", sspg_best), ("rw", 10.0)):
                for k, value in enumerate([top - 5, top + noise, top - 1]):
                    out.append(
                        base
                        | {"method": method, "phase": "training", "episode": k}
                        | {"team_return": value}
                    )
            for method, mean in (("mf_lstm_dqn", final - 3), ("sspg", sspg_mean), ("rw", 9.0)):
                for e, shift in enumerate((-1.0, 1.0)):
                    out.append(
                        base
                        | {"method": method, "phase": "evaluation", "episode": e}
                        | {"objective": mean + shift + noise, "team_return": mean + shift}
                    )
    return pd.DataFrame(out)


def test_the_protocol_check_reads_best_of_n_against_mean_and_best_both_ways():
    rows = _rows(final=50.0, sspg_mean=40.0, sspg_best=60.0)
    table = seed_values(rows)
    assert table["final"].round(0).eq(50).all() and table["sspg_best"].round(0).eq(60).all()
    assert table["sspg_mean"].round(0).eq(40).all() and table["n_episodes"].eq(3).all()
    found = {c["claim"]: c["verdict"] for c in claims(rows)}
    summary = [k for k in found if k.endswith("for more than three robots, in every setting")]

    def which(claim):
        return (
            "greedy"
            if "greedy policy" in claim
            else "mean"
            if "beats SSPG's mean" in claim
            else "best"
        )

    verdicts = {which(k): found[k] for k in summary}
    assert len(summary) == 3
    # beats SSPG's mean (50 > 40), not its best of N (50 < 60); the greedy policy (47) beats 40
    assert verdicts == {"mean": "confirmed", "best": "refuted", "greedy": "confirmed"}
    # the other way round
    found = {c["claim"]: c["verdict"] for c in claims(_rows(50.0, 60.0, 40.0))}
    assert {which(k): found[k] for k in summary} == {
        "mean": "refuted",
        "best": "confirmed",
        "greedy": "refuted",
    }
    # the 3-robot setting is judged but not in the summary (the paper's "more than three")
    three = [k for k in found if "3 robots" in k]
    assert three and all("5 robots" not in k for k in three)
    assert figures(rows)[0][1] == "protocol"
    # each record says under which protocol its verdict was reached
    for c in claims(rows):
        protocol = c["protocol"]
        assert protocol.endswith("; 5 seeds") and "fixed start cells per seed" in protocol
        if "greedy policy" in c["claim"]:
            assert "no best-of-N" in protocol and "the paper's" not in protocol
        elif "best of 3 episodes" in c["claim"]:
            assert protocol.startswith("the paper's") and "same best-of-N" in protocol
        else:
            assert protocol.startswith("the paper's") and "SSPG's mean" in protocol


def test_a_protocol_spec_is_checked_before_any_work(tmp_path):
    body = (
        'kind = "protocol"\ncheck = "protocol"\n[world]\nheight = 5\nwidth = 5\n'
        '[quick]\nmethods = ["sspg", "rw"]\nstart_rules = ["fixed"]\n'
    )
    (tmp_path / "p.toml").write_text(body)
    with pytest.raises(ValueError, match="needs a learner"):
        load_spec("p", tmp_path)
    (tmp_path / "p.toml").write_text(
        body.replace('"sspg", "rw"', '"mf_lstm_dqn", "sspg"').replace(
            '["fixed"]', '["fixed", "sometimes"]'
        )
    )
    with pytest.raises(ValueError, match="start_rules must be a list of \\['random', 'fixed'\\]"):
        load_spec("p", tmp_path)


def test_a_protocol_cell_plays_the_learners_start_sets_in_order():
    spec = load_spec("protocol")
    from suite.study.spec import expand

    cells = [c for c in expand(spec, quick=True) if c["seed"] == 0 and c["world"]["n_robots"] == 3]
    cell = next(c for c in cells if c["method"] == "sspg" and c["start_rule"] == "random")
    cell = cell | {"train_episodes": 6, "episodes": 2}
    _, rows, _ = run_cell(cell)
    training = rows[rows["phase"] == "training"]
    assert training["episode"].tolist() == list(range(6))
    assert training["epsilon"].iloc[0] == 1.0 and training["epsilon"].is_monotonic_decreasing
    assert (rows[rows["phase"] == "evaluation"]["objective"] > 0).all()
    fixed = next(c for c in cells if c["method"] == "rw" and c["start_rule"] == "fixed")
    assert fixed["world"]["starts"] == "fixed" and fixed["world"]["start_seed"] == 0


@pytest.mark.parametrize("starts", ["random", "fixed"])
@pytest.mark.parametrize("method", ["sspg", "rw"])
def test_batched_baseline_episodes_are_the_serial_episodes_draw_for_draw(method, starts):
    """play_baseline (many episodes on vectorised worlds) against run_episode one at a time:
    the same start cells and the same generator draws give the same team return and objective,
    SSPG exploring with a different ε each episode (random moves and random ties both drawn),
    across a batch boundary."""
    from suite.episodes import play_baseline, run_episode

    config = EnvConfig(height=9, width=9, n_robots=3, budget_pct=40.0, starts=starts)
    seeds = training_episode_seeds(4, 11)
    eps = [1.0, 0.5, 0.0, 0.3, 0.05, 0.9, 0.0, 0.2, 0.7, 0.1, 0.4] if method == "sspg" else None
    fast = play_baseline(config, method, seeds, eps, batch=4)
    env = InfoSamplingEnv(config)
    for k, seed in enumerate(seeds):
        options = {"epsilon": eps[k]} if eps else {}
        slow = run_episode(env, make(method, config, **options), seed)
        assert fast[k] == pytest.approx((slow["team_return"], slow["objective"]), abs=1e-9)
    values = [team for team, _ in fast]
    assert len(set(np.round(values, 9))) > 5  # the episodes differ: the draws are not shared


def test_batched_sspg_with_epsilon_one_plays_uniform_moves():
    """ε = 1: every move uniformly random among the admissible ones, far below SSPG's ε = 0
    return, and level with RW's (the same kind of walk, other draws)."""
    from suite.episodes import play_baseline

    config = EnvConfig(height=9, width=9, n_robots=2, budget_pct=40.0)
    greedy = play_baseline(config, "sspg", range(8))
    random_ = play_baseline(config, "sspg", range(8), [1.0] * 8)
    walk = play_baseline(config, "rw", range(8))
    assert np.mean([t for t, _ in greedy]) > np.mean([t for t, _ in random_]) + 1.0
    assert abs(np.mean([t for t, _ in random_]) - np.mean([t for t, _ in walk])) < 1.0


def test_play_baseline_rejects_what_it_cannot_play():
    from suite.episodes import play_baseline

    config = EnvConfig(height=6, width=6, n_robots=2, budget=3)
    with pytest.raises(ValueError, match="non-learning method.*mf_lstm_dqn"):
        play_baseline(config, "mf_lstm_dqn", [0])
    with pytest.raises(ValueError, match="one ε per episode \\(2\\), got 1"):
        play_baseline(config, "sspg", [0, 1], [0.5])
    with pytest.raises(ValueError, match="only SSPG explores"):
        play_baseline(config, "rw", [0], [0.5])
    with pytest.raises(ValueError, match="batch must be"):
        play_baseline(config, "rw", [0], batch=0)
    # a method without a batched form plays episode by episode, the same episodes
    from suite.episodes import run_episode

    lawn = play_baseline(config, "lawnmower", [3, 4])
    slow = run_episode(InfoSamplingEnv(config), make("lawnmower", config), 4)
    assert lawn[1] == pytest.approx((slow["team_return"], slow["objective"]))
