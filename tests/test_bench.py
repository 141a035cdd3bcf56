"""The benchmark runs and writes its table (speed is reported, never asserted)."""

import numpy as np
import pandas as pd
import pytest

from suite.bench import env as bench_env


@pytest.mark.slow
def test_bench_env_quick_writes_table(tmp_path):
    table = bench_env.run(quick=True, out_dir=tmp_path)
    saved = pd.read_csv(tmp_path / "env.csv")
    assert len(saved) == len(table) == 6  # both quick worlds are dense: rollout on each
    assert set(saved["benchmark"]) == {
        "random_rollout_robot_steps",
        "sspg_decisions",
        "rollout_decisions",
    }
    assert (saved["fast_per_s"] > 0).all() and (saved["naive_per_s"] > 0).all()
    # the planner and the plain rollout made the same decisions (run() raises otherwise)
    assert (saved["rollout_episode_seconds"] > 0).all()
    assert "speedup" in bench_env.format_table(table)
    roof = pd.read_csv(tmp_path / "roofline.csv")
    assert list(roof["benchmark"]) == ["vecenv_step", "sspg_evaluation", "rollout_evaluation"]
    assert (roof["flops_per_unit"] > 0).all() and (roof["roofline"] > 0).all()
    assert "roofline" in bench_env.format_table(table)


def test_the_roofline_counts_the_flops_of_the_shapes_it_logs():
    """The flop count is 2·w·r·i·c per logged product, the conditioners log every batched
    product while ``products()`` is open and nothing after, and the VecEnv step's count is the
    formula from its shapes: per timestep and matrix, 2·E·n·k·N (the factor's product) and
    2·E·n·n·N (L⁻¹G), k the columns conditioned before it."""
    from suite.bench import roofline
    from suite.env import EnvConfig
    from suite.env.batch import VectorisedWorlds

    assert roofline.flops([(2, 3, 4, 5), (1, 1, 1, 1)]) == 2 * 2 * 3 * 4 * 5 + 2
    cfg = EnvConfig(height=5, width=6, n_robots=3, budget=4)
    worlds = VectorisedWorlds(cfg, 4)
    with roofline.products() as log:
        worlds.reset([1, 2, 3, 4])
        for _ in range(cfg.budget_moves):
            worlds.step(np.zeros((4, 3), dtype=np.int64))
    e, n, big_n, k_mats = 4, 3, cfg.n_cells, 2  # mi_gain: Σ and Λ
    want = sum(
        2 * k_mats * e * n * (n * t) * big_n * (t > 0) + 2 * k_mats * e * n * n * big_n
        for t in range(cfg.budget_moves + 1)
    )
    assert roofline.flops(log) == want
    worlds.reset([1, 2, 3, 4])  # closed: nothing more is logged
    assert roofline.flops(log) == want
    assert roofline.product_seconds(log) > 0


@pytest.mark.slow
def test_bench_learners_quick_writes_table(tmp_path):
    from suite.bench import learners as bench_learners
    from suite.methods import METHODS

    table = bench_learners.run(quick=True, out_dir=tmp_path)
    saved = pd.read_csv(tmp_path / "learners.csv")
    learners = {n for n, c in METHODS.items() if c.learns}
    trained = set(saved.loc[saved["benchmark"] == "training_robot_steps", "method"])
    assert trained == learners | {"recurrent_ppo_sb3_defaults"}
    assert (saved["per_s"] > 0).all()
    split = saved[saved["method"].isin(learners)]
    assert (split["collect_seconds"] > 0).all() and (split["update_seconds"] >= 0).all()
    assert (split["collect_seconds"] <= split["seconds"]).all()
    vec = saved[saved["benchmark"] == "vecenv_robot_steps"].iloc[0]
    assert vec["vectorised_per_s"] > 0 and vec["env_by_env_per_s"] > 0 and vec["one_env_per_s"] > 0
    team = saved[saved["benchmark"] == "vecenv_team_gains_robot_steps"].iloc[0]
    assert team["obs_mode"] == "team_gains" and vec["obs_mode"] == "paper"
    assert team["vectorised_per_s"] > 0 and team["env_by_env_per_s"] > 0
    assert "one env's step_team loop" in bench_learners.format_table(table)
    assert "(team_gains input)" in bench_learners.format_table(table)


@pytest.mark.slow
def test_bench_costs_quick_writes_what_the_dry_run_reads(tmp_path):
    from suite.bench import costs
    from suite.study.dryrun import load_rates

    table = costs.run(quick=True, out_dir=tmp_path / "bench")
    kinds = set(table["benchmark"])
    assert {"bound_seconds", "eval_robot_steps", "train_seconds", "play_robot_steps"} <= kinds
    assert {"worker_start_seconds", "finish_seconds"} <= kinds
    assert (table["seconds"] >= 0).all()
    rates = load_rates(tmp_path)  # reads tmp_path/bench/costs.csv
    assert rates.sources["costs.csv"] == tmp_path / "bench" / "costs.csv"
    assert rates.bound and all(v > 0 for v in rates.bound.values())
    assert {"sspg", "rw"} <= set(rates.evaluation) and rates.train_costs
    assert set(rates.play) == {"sspg", "rw"}
    assert rates.worker_start > 0 and rates.finish > 0
    assert costs.format_table(table)


def test_the_costs_bench_times_training_at_the_comparisons_team_sizes():
    """A learner's rate per robot-step depends on the team (an SB3 learner steps 4 worlds × n
    robots at once): at paper scale each learner is timed on the Fig. 4 grid with 3, 7 and 10
    robots at the long budgets, and the dry run costs a cell by the team nearest its own."""
    from suite.bench import costs
    from suite.env import EnvConfig
    from suite.study.dryrun import Rates

    tasks = costs._train_tasks(quick=False)
    grids = {(t[1].height, t[1].n_robots) for t in tasks}
    assert grids == {(10, 3), (19, 3), (19, 7), (19, 10)}
    for robots in (3, 7, 10):
        timed = {t[2] for t in tasks if t[1].height == 19 and t[1].n_robots == robots}
        assert "mf_lstm_dqn" in timed and "dqn" in timed and "ppo_imitation" not in timed
    assert {t[1] for t in costs._train_tasks(quick=True)} == {costs.QUICK_SMALL}
    # the dry run: a 3- or 4-robot cell at 3 robots' rate, 5–8 at 7's, 9 or more at 10's
    world = {n: EnvConfig(height=19, width=19, n_robots=n, budget_pct=40.0) for n in (3, 7, 10)}
    per_s = {3: 1000.0, 7: 2000.0, 10: 4000.0}
    rates = Rates(
        train_costs={"dqn": {(19, 19, n, world[n].budget_moves): (0.0, per_s[n]) for n in per_s}}
    )
    for robots, expected in ((3, 3), (4, 3), (5, 7), (8, 7), (9, 10), (10, 10)):
        config = EnvConfig(height=19, width=19, n_robots=robots, budget_pct=40.0)
        assert rates.train_seconds("dqn", 4000, config) == pytest.approx(4000 / per_s[expected])
