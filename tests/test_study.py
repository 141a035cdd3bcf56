"""Studies: specs, outputs, resume after a kill, and the same rows on either executor."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import TINY_SPEC

from suite.env import EnvConfig
from suite.study import available_studies, expand, load_spec, run_study
from suite.study.__main__ import main as study_main
from suite.study.keys import cell_key
from suite.study.table import load_rows

TINY = TINY_SPEC

SLOW = (
    TINY.replace("episodes = 2", "episodes = 60")
    .replace("height = 6", "height = 12")
    .replace("width = 6", "width = 12")
    .replace("budget = 4", "budget = 10")
    .replace("seeds = 2", "seeds = 4")
)

WALL = ["episode_seconds", "train_seconds"]


@pytest.fixture
def studies(tmp_path):
    folder = tmp_path / "studies"
    folder.mkdir()
    (folder / "tiny.toml").write_text(TINY)
    (folder / "slow.toml").write_text(SLOW)
    return folder


def test_every_shipped_study_expands_at_both_scales():
    names = available_studies()
    assert {
        "uncertainty",
        "scaling",
        "convergence",
        "comparison",
        "distribution",
        "regression",
        "sensitivity",
        "ablation",
        "transfer",
    } <= set(names)
    for name in names:
        spec = load_spec(name)
        assert expand(spec, quick=True) and expand(spec, quick=False)
        assert len(expand(spec, quick=True)) <= len(expand(spec, quick=False))


def test_bad_study_inputs_fail_before_work(tmp_path, capsys):
    results = tmp_path / "results"
    for args, message in [
        (["nope"], "study must be one of"),
        (["regression", "--workers", "0"], "workers must be an integer ≥ 1"),
        (["regression", "--executor", "dask"], "argument --executor: invalid choice: 'dask'"),
        (["regression", "--address", "x:1"], "address: only with --executor ray"),
        (["regression", "--seeds", "0"], "seeds must be an integer ≥ 1"),
        (["regression", "--studies", str(tmp_path / "none")], "studies: no such folder"),
    ]:
        with pytest.raises(SystemExit) as info:
            study_main(args + ["--results", str(results), "--no-progress"])
        assert info.value.code == 2
        assert message in capsys.readouterr().err
    assert not results.exists()


def test_bad_spec_names_the_key(tmp_path):
    (tmp_path / "bad.toml").write_text(
        TINY.replace('methods = ["rw", "sspg"]', 'methods = ["rw", "magic"]', 1)
    )
    with pytest.raises(ValueError, match=r"bad.toml: \[paper\] method must be one of"):
        load_spec("bad", tmp_path)
    (tmp_path / "bad2.toml").write_text(TINY.replace("seeds = 2", "seedz = 2", 1))
    with pytest.raises(ValueError, match=r"unknown keys \['seedz'\]"):
        load_spec("bad2", tmp_path)
    (tmp_path / "bad3.toml").write_text(TINY.replace("n_robots = 2", "n_robots = 99"))
    with pytest.raises(ValueError, match=r"n_robots must be an integer in \[1, 35\]"):
        load_spec("bad3", tmp_path)


PAPER_ONLY = TINY.split("[quick]")[0]
LEARNER = TINY.replace('methods = ["rw", "sspg"]', 'methods = ["ppo", "mf_lstm_dqn"]')


@pytest.mark.parametrize(
    "text, message",
    [
        (TINY.replace('["rw", "sspg"]', "[]", 1), r"\[paper\] methods must name at least one"),
        (TINY.replace('methods = ["rw", "sspg"]\n', "", 1), r"\[paper\] methods must name at"),
        (TINY.replace('["rw", "sspg"]', '["rw", "sspg", "rw"]', 1), r"\['rw'\] more than once"),
        (TINY.replace('["rw", "sspg"]', '"rw"', 1), "must be a list of method names"),
        (
            LEARNER.replace("seeds = 2\n", 'seeds = 2\nobs_mode = ["paper", "paper"]\n', 1),
            r"obs_mode must name each input once, got \['paper'\]",
        ),
        (
            LEARNER + "[hyperparameters.ppo]\ngamma = 1.5\n",
            r"\[hyperparameters.ppo\] gamma must be a number in \[0, 1\], got 1.5",
        ),
        (
            LEARNER + '[hyperparameters.ppo]\nlearning_rate = "fast"\n',
            "learning_rate must be a number, got 'fast'",
        ),
        (
            LEARNER + "[hyperparameters.mf_lstm_dqn]\nhidden_size = -4\n",
            "hidden_size must be an integer ≥ 1, got -4",
        ),
        (
            LEARNER + "[hyperparameters.mf_lstm_dqn]\nshared = 1\n",
            "shared must be true or false, got 1",
        ),
        (
            LEARNER + "[variants.ppo]\nslow = { learning_rate = 0 }\n",
            r"\[variants.ppo\] slow learning_rate must be a number > 0, got 0",
        ),
        (TINY.split("[paper]")[0], r"a spec needs a \[paper\] or a \[quick\] table"),
    ],
)
def test_a_spec_is_checked_whole_when_read(tmp_path, text, message):
    (tmp_path / "bad.toml").write_text(text)
    with pytest.raises(ValueError, match=message):
        load_spec("bad", tmp_path)


def test_a_scale_the_spec_does_not_give_is_refused_before_any_work(tmp_path, capsys):
    (tmp_path / "studies").mkdir()
    (tmp_path / "studies" / "paper_only.toml").write_text(PAPER_ONLY)
    results = tmp_path / "results"
    spec = load_spec("paper_only", tmp_path / "studies")
    assert expand(spec, quick=False)  # its paper scale is whole
    with pytest.raises(SystemExit) as stop:
        study_main(
            [
                "paper_only",
                "--quick",
                "--studies",
                str(tmp_path / "studies"),
                "--results",
                str(results),
                "--no-progress",
            ]
        )
    assert stop.value.code == 2
    assert (
        "paper_only.toml has no [quick] table (run it without --quick)" in capsys.readouterr().err
    )
    assert not results.exists()
    # the values a spec may give pass: each learner's defaults, and SB3's gradient_steps = -1
    ok = LEARNER + "[hyperparameters.ppo]\ngamma = 1.0\nent_coef = 0.0\n"
    ok += '[hyperparameters.mf_lstm_dqn]\nlearning_starts = 0\ntarget = "boltzmann"\n'
    (tmp_path / "ok.toml").write_text(ok)
    assert load_spec("ok", tmp_path).hyperparameters["ppo"]["gamma"] == 1.0
    (tmp_path / "dqn.toml").write_text(
        TINY.replace('["rw", "sspg"]', '["dqn"]') + "[hyperparameters.dqn]\ngradient_steps = -1\n"
    )
    assert load_spec("dqn", tmp_path).hyperparameters["dqn"]["gradient_steps"] == -1


def test_outputs_and_resume(studies, tmp_path):
    spec = load_spec("tiny", studies)
    results, reports = tmp_path / "results", tmp_path / "reports"
    out = run_study(
        "tiny", quick=True, results_dir=results, reports_dir=reports, progress=False, spec=spec
    )
    rows = load_rows(out)
    assert len(rows) == 2 * 2 * 2 * 2  # methods × seeds × episodes × robots
    assert {
        "upper_bound",
        "optimality_ratio",
        "cell",
        "lengthscale",
        "nugget",
        "prior_cond",
    } <= set(rows.columns)
    assert (rows["objective"] <= rows["upper_bound"] + 1e-9).all()
    # every row carries its prior's conditioning, cond Σ of the dense covariance
    from suite.env.env import prior_of

    dense = np.linalg.cond(prior_of(EnvConfig(height=6, width=6)).covariance())
    assert np.allclose(rows["prior_cond"], dense, rtol=1e-6)
    meta = json.loads((out / "meta.json").read_text())
    assert meta["cells"] == 4 and meta["cells_run_now"] == 4 and meta["versions"]["numpy"]
    assert (out / "objective.png").stat().st_size > 5000
    nb = json.loads((reports / "quick" / "tiny.ipynb").read_text())
    outputs = [o for c in nb["cells"] if c["cell_type"] == "code" for o in c["outputs"]]
    assert outputs and not [o for o in outputs if o["output_type"] == "error"]
    assert (reports / "quick" / "tiny.html").stat().st_size > 10_000
    # resume: a finished cell is never run twice
    assert not list((out / "cells").glob("*.json"))  # packed into the table and manifest
    manifest = json.loads((out / "cells.json").read_text())
    kept = {e["key"]: e for e in manifest["cells"][1:]}
    manifest["cells"] = manifest["cells"][1:]  # as if the first cell had never finished
    (out / "cells.json").write_text(json.dumps(manifest))
    again = run_study(
        "tiny", quick=True, results_dir=results, reports_dir=None, progress=False, spec=spec
    )
    meta = json.loads((again / "meta.json").read_text())
    assert meta["cells_run_now"] == 1
    now = {e["key"]: e for e in json.loads((out / "cells.json").read_text())["cells"]}
    assert all(now[k]["wall_seconds"] == e["wall_seconds"] for k, e in kept.items())
    assert len(meta["runs"]) == 2 and meta["runs"][-1]["cells_run"] == 1
    rerun = load_rows(again)
    cols = [c for c in rows.columns if c not in WALL]
    assert rerun[cols].equals(rows[cols])


@pytest.mark.slow
def test_killed_study_resumes_without_duplicates(studies, tmp_path):
    results = tmp_path / "results"
    cmd = [
        sys.executable,
        "-m",
        "suite.study",
        "slow",
        "--studies",
        str(studies),
        "--results",
        str(results),
        "--no-report",
        "--no-progress",
    ]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    store = results / "slow" / "cells"
    deadline = time.time() + 120
    while time.time() < deadline and len(list(store.glob("*.json"))) < 2:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done = sorted(store.glob("*.json"))
    assert 2 <= len(done) < 8, "kill it part-way"
    assert not (results / "slow" / "rows.csv.xz").exists()
    for marker in done:  # every marked cell has its whole rows file
        assert len(pd.read_csv(marker.with_name(marker.stem + ".csv.gz"))) == 60 * 2
    walls = {p.stem: json.loads(p.read_text())["wall_seconds"] for p in done}
    subprocess.run(cmd, check=True, capture_output=True)
    rows = load_rows(results / "slow")
    assert len(rows) == 2 * 4 * 60 * 2
    assert not rows.duplicated(subset=["cell", "episode", "robot"]).any()
    # the finished cells were packed into the table as they were, not run again
    manifest = json.loads((results / "slow" / "cells.json").read_text())["cells"]
    assert {e["key"]: e["wall_seconds"] for e in manifest if e["key"] in walls} == walls
    assert not list(store.glob("*.json"))  # the working area is empty again
    assert json.loads((results / "slow" / "meta.json").read_text())["cells_run_now"] == 8 - len(
        done
    )


@pytest.mark.slow
def test_local_pool_and_ray_give_identical_rows(studies, tmp_path):
    pytest.importorskip("ray")
    spec = load_spec("tiny", studies)
    frames = []
    for executor, workers in (("local", 1), ("local", 2), ("ray", 2)):
        out = run_study(
            "tiny",
            quick=True,
            workers=workers,
            executor=executor,
            results_dir=tmp_path / f"{executor}{workers}",
            reports_dir=None,
            progress=False,
            spec=spec,
        )
        frames.append(load_rows(out))
    cols = [c for c in frames[0].columns if c not in WALL]
    assert frames[0][cols].equals(frames[1][cols])
    assert frames[0][cols].equals(frames[2][cols])


LEARNING = (
    TINY.replace('methods = ["rw", "sspg"]', 'methods = ["rw", "mf_lstm_dqn"]').replace(
        "episodes = 2", 'episodes = 1\nobs_mode = ["paper", "local"]\ntrain_episodes = 20'
    )
    + "\n[hyperparameters.mf_lstm_dqn]\nbatch_size = 4\nlearning_starts = 4\n"
)


def test_inputs_are_swept_for_learners_and_heuristics_run_once(tmp_path):
    (tmp_path / "learn.toml").write_text(LEARNING)
    cells = expand(load_spec("learn", tmp_path), quick=True)
    learners = [c for c in cells if c["method"] == "mf_lstm_dqn"]
    assert sorted(c["world"]["obs_mode"] for c in learners) == ["local", "local", "paper", "paper"]
    assert len([c for c in cells if c["method"] == "rw"]) == 2  # once per seed, not per input
    hyper = learners[0]["hyperparameters"]
    assert hyper["batch_size"] == 4 and hyper["learning_rate"] == 1e-3  # full, resolved
    assert "hyperparameters" not in next(c for c in cells if c["method"] == "rw")


def test_a_learner_with_its_own_inputs_gets_cells_at_those_only(tmp_path):
    own = LEARNING.replace(
        'methods = ["rw", "mf_lstm_dqn"]', 'methods = ["rw", "mf_lstm_dqn", "ppo"]'
    ).replace("train_episodes = 20", 'train_episodes = 20\ninputs = { ppo = ["gains"] }')
    (tmp_path / "own.toml").write_text(own)
    cells = expand(load_spec("own", tmp_path), quick=True)
    by = {
        m: sorted(c["world"]["obs_mode"] for c in cells if c["method"] == m)
        for m in ("rw", "mf_lstm_dqn", "ppo")
    }
    assert by == {
        "rw": ["paper", "paper"],  # heuristics at the first swept input only
        "mf_lstm_dqn": ["local", "local", "paper", "paper"],  # the sweep, not ppo's input
        "ppo": ["gains", "gains"],
    }
    # the other cells are those of the spec without ppo: their keys do not move
    (tmp_path / "plain").mkdir()
    (tmp_path / "plain" / "own.toml").write_text(LEARNING)
    plain = {cell_key(c) for c in expand(load_spec("own", tmp_path / "plain"), quick=True)}
    assert plain == {cell_key(c) for c in cells if c["method"] != "ppo"}


def test_lengthscale_and_grid_vary_the_world_one_at_a_time_around_the_base(tmp_path):
    swept = TINY.replace(
        "episodes = 2\nmethods",
        "episodes = 2\nlengthscale = [0.5, 1.0]\ngrid = [4, 6, 8]\nmethods",
        1,
    )
    (tmp_path / "sweep.toml").write_text(swept)
    cells = expand(load_spec("sweep", tmp_path), quick=False)
    worlds = [(c["world"]["lengthscale"], c["world"]["height"], c["world"]["width"]) for c in cells]
    # each lengthscale on the base 6×6, each grid at the base ℓ = 1; the base world once
    assert list(dict.fromkeys(worlds)) == [(0.5, 6, 6), (1.0, 6, 6), (1.0, 4, 4), (1.0, 8, 8)]
    assert len(cells) == 4 * 2 * 2  # worlds × seeds × methods
    # the base world's cells are those of the spec without the sweep: their keys do not move
    (tmp_path / "plain").mkdir()
    (tmp_path / "plain" / "sweep.toml").write_text(TINY)
    plain = {cell_key(c) for c in expand(load_spec("sweep", tmp_path / "plain"), quick=False)}
    assert plain == {cell_key(c) for c, w in zip(cells, worlds) if w == (1.0, 6, 6)}
    for bad, message in [
        ("lengthscale = [0]", r"lengthscale must be a list of numbers in \[0.001, 1000\], got 0"),
        ('lengthscale = ["1"]', r"lengthscale must be a list of numbers in .*, got '1'"),
        ("lengthscale = [5000.0]", r"lengthscale must be a list of numbers in .*, got 5000.0"),
        ("grid = [1]", r"grid must be a list of integers ≥ 2 \(the side of a square grid\), got 1"),
        ("grid = [6.5]", r"grid must be a list of integers ≥ 2"),
    ]:
        (tmp_path / "bad.toml").write_text(
            TINY.replace("episodes = 2\n", f"episodes = 2\n{bad}\n", 1)
        )
        with pytest.raises(ValueError, match=r"bad.toml: \[paper\] " + message):
            load_spec("bad", tmp_path)


def test_variants_of_a_learner_run_beside_it_and_carry_their_name(tmp_path):
    variants = "\n[variants.mf_lstm_dqn]\nno_mean_action = { meanfield = { zeroed = true } }\n"
    folder = tmp_path / "studies"
    folder.mkdir()
    (folder / "abl.toml").write_text(
        LEARNING.replace('obs_mode = ["paper", "local"]', 'obs_mode = ["paper"]') + variants
    )
    spec = load_spec("abl", folder)
    cells = expand(spec, quick=True)
    learners = [c for c in cells if c["method"] == "mf_lstm_dqn"]
    # two seeds: the learner and its variant in each
    want = ["", "", "no_mean_action", "no_mean_action"]
    assert sorted(c.get("variant", "") for c in learners) == want
    ablated = [c for c in learners if c.get("variant") == "no_mean_action"]
    assert all(
        c["meanfield"] == {"include_self": False, "radius": None, "zeroed": True} for c in ablated
    )
    assert all(c["hyperparameters"] == learners[0]["hyperparameters"] for c in ablated)
    assert all(c["hyperparameters"]["batch_size"] == 4 for c in ablated)  # over the spec's own
    # the learner's own cells are those of the spec without variants: their keys do not move
    (tmp_path / "plain").mkdir()
    (tmp_path / "plain" / "abl.toml").write_text(
        LEARNING.replace('obs_mode = ["paper", "local"]', 'obs_mode = ["paper"]')
    )
    plain = {cell_key(c) for c in expand(load_spec("abl", tmp_path / "plain"), quick=True)}
    assert plain == {cell_key(c) for c in cells if "variant" not in c}
    out = run_study(
        "abl", quick=True, results_dir=tmp_path / "r", reports_dir=None, progress=False, spec=spec
    )
    rows = load_rows(out)
    by = rows.groupby(rows["variant"].fillna("-"))["method"].unique()
    assert sorted(by.index) == ["-", "no_mean_action"] and list(by["no_mean_action"]) == [
        "mf_lstm_dqn"
    ]
    for bad, message in [
        ("[variants.rw]\nx = { a = 1 }\n", r"\[variants.rw\]: method must be a learner"),
        (
            "[variants.mf_lstm_dqn]\nx = { colour = 1 }\n",
            r"x must be a non-empty table of options of 'mf_lstm_dqn'; unknown: \['colour'\]",
        ),
        (
            '[variants.mf_lstm_dqn]\n"no mean" = { shared = false }\n',
            "variant name must be letters, digits and underscores",
        ),
        ("[variants.mf_lstm_dqn]\nx = 3\n", "x must be a non-empty table of options"),
    ]:
        (folder / "bad.toml").write_text(LEARNING + "\n" + bad)
        with pytest.raises(ValueError, match=message):
            load_spec("bad", folder)


def test_a_hyperparameter_change_reruns_that_learners_cells_only(tmp_path):
    folder = tmp_path / "studies"
    folder.mkdir()
    (folder / "learn.toml").write_text(LEARNING)
    kwargs = dict(quick=True, results_dir=tmp_path / "r", reports_dir=None, progress=False)
    out = run_study("learn", spec=load_spec("learn", folder), **kwargs)
    assert json.loads((out / "meta.json").read_text())["cells_run_now"] == 6
    rows = load_rows(out)
    assert set(rows.loc[rows["method"] == "mf_lstm_dqn", "obs_mode"]) == {"paper", "local"}
    claims = json.loads((out / "claims.json").read_text())
    keys = {"claim", "statistic", "value", "threshold", "verdict", "detail", "protocol"}
    assert claims and keys == set(claims[0])
    (folder / "learn.toml").write_text(LEARNING.replace("batch_size = 4", "batch_size = 8"))
    out = run_study("learn", spec=load_spec("learn", folder), **kwargs)
    assert json.loads((out / "meta.json").read_text())["cells_run_now"] == 4  # the learner's


def test_spec_errors_for_checks_hyperparameters_and_inputs(tmp_path):
    for text, message in [
        (TINY.replace('check = "objectives"\n', ""), "check must be one of"),
        (TINY.replace('check = "objectives"', 'check = "magic"'), "check must be one of"),
        (LEARNING.replace("batch_size = 4", "batch_sise = 4"), r"unknown keys \['batch_sise'\]"),
        (TINY + "\n[hyperparameters.rw]\nx = 1\n", "method must be a learner"),
        (TINY.replace("episodes = 2", 'episodes = 2\nobs_mode = ["papr"]', 1), "obs_mode must be"),
        (
            TINY.replace('kind = "evaluate"', 'kind = "evaluate"\nquik = 1'),
            r"unknown keys \['quik'\]",
        ),
        (TINY.replace("height = 6", "heigth = 6"), r"\[world\]"),
        (
            TINY.replace("episodes = 2", 'episodes = 2\ninputs = { sspg = ["gains"] }', 1),
            r"inputs: 'sspg' must be a learner among the methods",
        ),
        (
            LEARNING.replace(
                "train_episodes = 20", "train_episodes = 20\ninputs = { mf_lstm_dqn = [] }"
            ),
            r"inputs.mf_lstm_dqn must be a non-empty list of distinct inputs",
        ),
        (
            LEARNING.replace(
                "train_episodes = 20", 'train_episodes = 20\ninputs = { mf_lstm_dqn = ["gain"] }'
            ),
            r"inputs.mf_lstm_dqn must be a non-empty list",
        ),
        (
            LEARNING.replace('methods = ["rw", "mf_lstm_dqn"]', 'methods = ["rw", "ppo_residual"]'),
            r"'ppo_residual' trains on obs_mode in \['team_gains', 'gains'\] only",
        ),
    ]:
        (tmp_path / "bad.toml").write_text(text)
        with pytest.raises(ValueError, match=message):
            load_spec("bad", tmp_path)


def test_paper_scale_with_few_seeds_warns(studies, tmp_path, capsys):
    spec = load_spec("tiny", studies)
    assert spec.warnings(quick=True) == []
    assert "fewer than 5" in spec.warnings(quick=False)[0]
    assert spec.warnings(quick=False, seeds=5) == []
    study_main(
        [
            "tiny",
            "--studies",
            str(studies),
            "--results",
            str(tmp_path / "r"),
            "--no-report",
            "--no-progress",
        ]
    )
    assert "warning: tiny: 2 seeds at paper scale" in capsys.readouterr().err
    meta = json.loads((tmp_path / "r" / "tiny" / "meta.json").read_text())
    assert meta["warnings"] and "fewer than 5" in meta["warnings"][0]


@pytest.mark.parametrize("method", ["dqn", "recurrent_ppo"])
def test_a_cell_is_not_changed_by_running_it(tmp_path, method):
    """SB3 adds entries to policy_kwargs in place: the cell (and its key) must not see them."""
    import copy

    from suite.study.cells import run_cell
    from suite.study.keys import cell_key

    text = TINY.replace('methods = ["rw", "sspg"]', f'methods = ["{method}"]\ntrain_timesteps = 64')
    (tmp_path / "one.toml").write_text(text)
    cell = expand(load_spec("one", tmp_path), quick=True)[0]
    before = copy.deepcopy(cell)
    key, rows, _ = run_cell(cell)
    assert cell == before and key == cell_key(before)
    assert (rows["cell"] == key).all()


# ------------------------------------------------------------------ where things are, dry run

BENCH_LEARNERS = "benchmark,method,per_s\ntraining_robot_steps,ppo,100\nvecenv_overhead,,1e9\n"
BENCH_ENV = (
    "benchmark,height,width,n_robots,fast_per_s\n"
    "random_rollout_robot_steps,6,6,2,16\nsspg_decisions,6,6,2,8\n"
    "random_rollout_robot_steps,64,64,100,1\nsspg_decisions,64,64,100,1\n"
)
#: ppo's small-world figures (a fixed second, 200 robot-steps/s of training, 4/s acting), one
#: bound of 0.25 s, 3 s for a worker to start and 5 s for the claims, figures and report
BENCH_COSTS = (
    "benchmark,method,seconds,per_s,height,width,n_robots,budget_moves\n"
    "bound_seconds,,0.25,,6,6,2,4\n"
    "eval_robot_steps,ppo,,4,6,6,2,4\n"
    "train_seconds,ppo,1,200,6,6,2,4\n"
    "worker_start_seconds,,3,,,,,\n"
    "finish_seconds,,5,,,,,\n"
)
#: 6×6, 2 robots, 4 moves: 8 robot-steps an episode, 2 episodes a cell, 2 seeds
ESTIMATE = TINY.replace(
    'methods = ["rw", "sspg"]', 'methods = ["rw", "sspg", "ppo", "dqn"]'
).replace("[paper]", "[paper]\ntrain_timesteps = 800", 1)


def _tree(folder):
    return {
        p.relative_to(folder): (p.stat().st_size, p.stat().st_mtime_ns)
        for p in sorted(folder.rglob("*"))
    }


def test_a_study_in_the_current_folder_comes_first_and_results_go_under_it(
    tmp_path, monkeypatch, capsys
):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "studies").mkdir()
    (tmp_path / "studies" / "tiny.toml").write_text(TINY)
    (tmp_path / "studies" / "regression.toml").write_text(TINY)
    assert {"tiny", "regression", "comparison"} <= set(available_studies())
    assert load_spec("tiny").path == tmp_path / "studies" / "tiny.toml"
    assert load_spec("regression").path == tmp_path / "studies" / "regression.toml"
    assert load_spec("comparison").path.parent.name == "studies"  # the shipped one
    assert "--dry-run" in _help(capsys) and "./studies" in _help(capsys)
    with pytest.raises(SystemExit):  # a shadowed regression spec is not the shipped one
        study_main(["regression", "--update-baseline", "--no-progress"])
    assert "only for the shipped regression" in capsys.readouterr().err
    assert study_main(["tiny", "--quick", "--no-report", "--no-progress"]) == 0
    assert (tmp_path / "results" / "tiny" / "quick" / "rows.csv.xz").is_file()


def test_a_spec_that_cannot_be_read_is_left_out_and_stops_only_its_own_run(
    tmp_path, monkeypatch, capsys
):
    from suite.study import spec as spec_module
    from suite.study.spec import record_studies

    monkeypatch.chdir(tmp_path)
    (tmp_path / "studies").mkdir()
    (tmp_path / "studies" / "tiny-old.toml").write_text(TINY)  # not a study name
    (tmp_path / "studies" / "draft.toml").write_text("kind = [\n")  # not TOML
    names = available_studies()
    available_studies()  # a second listing in the same command says nothing more
    said = capsys.readouterr().err.splitlines()
    line = f"note: study spec left out: {tmp_path / 'studies' / 'tiny-old.toml'}: a study's name "
    assert said == [line + "is letters, digits and underscores"]  # one line, no source quoted
    record = record_studies()  # the record's policy: it reads no spec of its own folder
    spec_module.flagged_studies(tmp_path / "studies")  # a folder's own `all` reads every spec
    assert "draft.toml: not valid TOML" in capsys.readouterr().err
    assert "tiny-old" not in names and "draft" in names and "comparison" in names
    shipped = [p.stem for p in spec_module.STUDIES_DIR.glob("*.toml")]
    assert set(record) <= set(shipped) and "comparison" in record and "draft" not in record
    # the shipped studies, --help and the dry run still work beside them
    assert "--dry-run" in _help(capsys)
    assert study_main(["scaling", "--quick", "--dry-run", "--no-progress"]) == 0
    assert "nothing written" in capsys.readouterr().out
    # the broken spec stops its own run, with one line naming the file, before any work
    for name, why in (("draft", "draft.toml: not valid TOML"), ("tiny-old", "letters, digits")):
        with pytest.raises(SystemExit) as stop:
            study_main([name, "--quick", "--no-progress"])
        assert stop.value.code == 2 and why in capsys.readouterr().err
    assert not (tmp_path / "results").exists()


def _help(capsys):
    with pytest.raises(SystemExit):
        study_main(["--help"])
    return capsys.readouterr().out


def test_dry_run_counts_stored_cells_estimates_from_the_bench_and_writes_nothing(
    tmp_path, monkeypatch, capsys
):
    from suite.study.dryrun import BENCH_DIR, load_rates, plan

    monkeypatch.chdir(tmp_path)
    (tmp_path / "studies").mkdir()
    (tmp_path / "studies" / "tiny.toml").write_text(TINY)
    (tmp_path / "studies" / "estimate.toml").write_text(ESTIMATE)
    shipped = load_rates(tmp_path / "results")  # no ./results/bench: the copy in the package
    assert shipped.sources["learners.csv"].parent == BENCH_DIR and shipped.train
    run_study("tiny", quick=True, reports_dir=None, progress=False)
    bench = tmp_path / "results" / "bench"
    bench.mkdir()
    (bench / "learners.csv").write_text(BENCH_LEARNERS)
    (bench / "env.csv").write_text(BENCH_ENV)
    (bench / "costs.csv").write_text(BENCH_COSTS)
    before = _tree(tmp_path)

    # per seed: rw 16 steps at 16/s (env.csv) = 1 s, sspg 16 at 8/s = 2 s, ppo 1 + 800/200 to
    # train and 16/4 to act = 9 s, and dqn has no training figure: 24 s of cells. The bounds: 2
    # seeds × 2 episodes, each 0.25 s once per worker that runs one of its 4 cells. Then 3 s of
    # start-up (the command's own, then the workers') and 5 s of claims, figures and report.
    p = plan(load_spec("estimate"), quick=False, seeds=None, results_dir="results")
    assert len(p.cells) == 8 and p.usable == 0 and p.stored == 0
    assert p.bound_seconds(workers=1) == 1.0 and p.bound_seconds(workers=8) == 4.0
    assert p.seconds(workers=1) == (36.0, 25.0, 9.0)  # 2 × 3 s: the command's, the workers'
    assert p.seconds(workers=2) == (24.0, 26.0, 9.0)
    assert p.seconds(workers=8) == (20.0, 28.0, 9.0)  # never less than the longest cell
    assert p.missing() == {"dqn training (learners.csv, costs.csv)": 2}
    done = plan(load_spec("tiny"), quick=True, seeds=None, results_dir="results")
    assert done.usable == done.stored == len(done.cells) == 4 and done.to_run == []
    paper = plan(load_spec("tiny"), quick=False, seeds=3, results_dir="results")
    assert paper.usable == 0 and len(paper.cells) == 6

    assert study_main(["estimate", "--dry-run", "--workers", "2"]) == 0
    out = capsys.readouterr().out
    assert "estimate (test, paper scale): 8 cells" in out and "0 stored and usable, 8 to run" in out
    assert "estimated wall time with 2 workers: 24 s (cell time 26 s" in out
    assert "no bench figure for dqn training (learners.csv, costs.csv): 2 cells" in out
    assert "an estimate, not a bound" in out
    assert f"bench learners.csv: {Path('results') / 'bench' / 'learners.csv'}" in out
    assert study_main(["tiny", "--quick", "--dry-run"]) == 0
    assert "4 stored and usable, 0 to run" in capsys.readouterr().out
    assert study_main(["all", "--dry-run", "--studies", "studies"]) == 0
    assert "all 2 studies: 12 cells, 0 stored and usable, 12 to run" in capsys.readouterr().out
    assert _tree(tmp_path) == before  # no folder, marker or row written


def test_all_runs_the_record_in_figure_order_and_leaves_side_studies_out(tmp_path):
    from suite.study.spec import record_studies

    assert record_studies() == [
        "uncertainty",
        "scaling",
        "convergence",
        "comparison",
        "protocol",  # Fig. 5 under the paper's protocol
        "distribution",
        "ablation",  # no paper figure: after those that have one, by name
        "beyond",
        "optimality",
        "sensitivity",
        "transfer",
    ]
    body = 'kind = "evaluate"\ncheck = "objectives"\n[world]\nheight = 4\nwidth = 4\n'
    body += '[paper]\nmethods = ["rw"]\n'
    (tmp_path / "b.toml").write_text('figure = "Fig. 3"\n' + body)
    (tmp_path / "a.toml").write_text('figure = "Fig. 10"\n' + body)
    (tmp_path / "side.toml").write_text('figure = "Fig. 2"\nrecord = false\n' + body)
    (tmp_path / "none.toml").write_text(body)
    assert record_studies(tmp_path) == ["b", "a", "none"]
    (tmp_path / "bad.toml").write_text('record = "yes"\n' + body)
    with pytest.raises(ValueError, match="record must be true or false"):
        load_spec("bad", tmp_path)
    for bad in ('"one string"', '[""]', "[1]"):
        (tmp_path / "bad.toml").write_text(f"deviations = {bad}\n" + body)
        with pytest.raises(ValueError, match="deviations must be a list of non-empty strings"):
            load_spec("bad", tmp_path)


def test_transfer_from_evaluates_a_learner_at_every_other_team_size(tmp_path):
    robots = "seeds = 2\nepisodes = 2\nrobots = [2, 3]\ntransfer_from = [3]\n"
    body = LEARNING.replace('obs_mode = ["paper", "local"]', 'obs_mode = ["paper"]').replace(
        "seeds = 2\nepisodes = 1\n", robots
    )
    folder = tmp_path / "studies"
    folder.mkdir()
    # one network per robot acts for its own team only: refused before any work
    (folder / "move.toml").write_text(body)
    with pytest.raises(ValueError, match="transfer_from.*one network per robot.*shared = true"):
        load_spec("move", folder)
    body += "shared = true\n"  # one network for every robot: it acts for any team size
    (folder / "move.toml").write_text(body)
    spec = load_spec("move", folder)
    cells = expand(spec, quick=True)
    learners = [c for c in cells if c["method"] == "mf_lstm_dqn"]
    assert {c["world"]["n_robots"]: c.get("transfer_to") for c in learners} == {2: None, 3: [2]}
    (tmp_path / "plain").mkdir()
    (tmp_path / "plain" / "move.toml").write_text(body.replace("transfer_from = [3]\n", ""))
    plain = {cell_key(c) for c in expand(load_spec("move", tmp_path / "plain"), quick=True)}
    # the same cells as without transfer_from, the moved learners' with their transfer_to
    unmoved = [{k: v for k, v in c.items() if k != "transfer_to"} for c in cells]
    assert plain == {cell_key(c) for c in unmoved}
    out = run_study(
        "move", quick=True, results_dir=tmp_path / "r", reports_dir=None, progress=False, spec=spec
    )
    rows = load_rows(out)
    learned = rows[rows["method"] == "mf_lstm_dqn"]
    pairs = learned.groupby(["train_robots", "n_robots"], dropna=False).size()
    # trained with 3: evaluated with 3 and with 2 (2 seeds × 2 episodes × robots); trained with 2: not moved
    assert pairs[(3.0, 3)] == 2 * 2 * 3 and pairs[(3.0, 2)] == 2 * 2 * 2
    assert learned.loc[learned["n_robots"] == 2, "train_robots"].isna().sum() == 2 * 2 * 2
    moved = learned[(learned["train_robots"] == 3) & (learned["n_robots"] == 2)]
    assert (moved["budget_moves"] == EnvConfig(**{**spec.world, "n_robots": 2}).budget_moves).all()
    assert (rows["objective"] <= rows["upper_bound"] + 1e-9).all()
    # --dry-run counts the moved policy's evaluations too
    from suite.study.dryrun import cell_cost, load_rates

    rates = load_rates(tmp_path / "none")
    mover = next(c for c in learners if "transfer_to" in c)
    still = {k: v for k, v in mover.items() if k != "transfer_to"}
    there = EnvConfig(**{**spec.world, "n_robots": 2})
    extra = cell_cost(mover, rates).eval_steps - cell_cost(still, rates).eval_steps
    assert extra == mover["episodes"] * 2 * there.budget_moves
    (folder / "bad.toml").write_text(body.replace("transfer_from = [3]", "transfer_from = [4]"))
    with pytest.raises(
        ValueError,
        match=r"transfer_from must be a list of robot counts of the sweep's robots \[2, 3\], got 4",
    ):
        load_spec("bad", folder)


def test_dry_run_scales_the_planner_rate_by_robots_moves_and_grid_cells(tmp_path):
    """A rollout decision completes the episode for the team over the grid: from a bench world of
    10 robots × 14 moves × 361 cells at 64 decisions/s, a world with 7 × 21 × 361 runs at
    64 · 140/147 and one of 7 × 59 × 1024 at 64 · 140·361/(413·1024); SSPG keeps its bench rate."""
    from suite.study.dryrun import load_rates

    bench = tmp_path / "bench"
    bench.mkdir()
    (bench / "env.csv").write_text(
        "benchmark,height,width,n_robots,budget_moves,fast_per_s\n"
        "rollout_decisions,19,19,10,14,64\nsspg_decisions,19,19,10,14,6000\n"
    )
    rates = load_rates(tmp_path)
    same = EnvConfig(height=19, width=19, n_robots=10, budget_pct=40.0)
    assert same.budget_moves == 14 and rates.env_rate(same, "planner")[0] == pytest.approx(64)
    seven = same.replace(n_robots=7)
    assert seven.budget_moves == 21
    assert rates.env_rate(seven, "planner")[0] == pytest.approx(64 * 140 / 147)
    large = seven.replace(height=32, width=32)
    assert large.budget_moves == 59
    expected = 64 * 140 * 361 / (7 * 59 * 1024)
    assert rates.env_rate(large, "planner") == (pytest.approx(expected), (19, 19, 10))
    assert rates.env_rate(large, "sspg")[0] == pytest.approx(6000)  # not scaled
    # a bench file without budget_moves: the nearest world's rate as it is
    (bench / "env.csv").write_text(
        "benchmark,height,width,n_robots,fast_per_s\nrollout_decisions,19,19,10,64\n"
    )
    assert load_rates(tmp_path).env_rate(large, "planner")[0] == pytest.approx(64)


def test_dry_run_costs_the_protocol_baselines_best_of_n_at_the_batched_rate(tmp_path):
    """A protocol baseline's N training episodes are played many at once (play_baseline):
    N · 8 robot-steps at costs.csv's play rate (800/s), its evaluation at the evaluation rate
    (4/s); without a play rate, all at the evaluation rate."""
    from suite.study.dryrun import cell_cost, load_rates

    bench = tmp_path / "bench"
    bench.mkdir()
    head = "benchmark,method,seconds,per_s,height,width,n_robots,budget_moves\n"
    play = "play_robot_steps,sspg,,800,6,6,2,4\n"
    (bench / "costs.csv").write_text(head + "eval_robot_steps,sspg,,4,6,6,2,4\n" + play)
    world = EnvConfig(height=6, width=6, n_robots=2, budget=4).to_dict()
    cell = {"kind": "protocol", "method": "sspg", "world": world, "seed": 0}
    cell |= {"train_episodes": 400, "episodes": 2}
    cost = cell_cost(cell, load_rates(tmp_path))
    assert cost.eval_steps == 402 * 8
    assert cost.seconds == pytest.approx(400 * 8 / 800 + 2 * 8 / 4)
    (bench / "costs.csv").write_text(head + "eval_robot_steps,sspg,,4,6,6,2,4\n")
    assert cell_cost(cell, load_rates(tmp_path)).seconds == pytest.approx(402 * 8 / 4)


def test_two_learners_sharing_their_own_input_get_each_cell_once(tmp_path):
    (tmp_path / "own.toml").write_text(
        'kind = "evaluate"\ncheck = "versus_sspg"\n[world]\nheight = 6\nwidth = 6\n'
        "[quick]\nseeds = 2\nepisodes = 1\nrobots = [2, 3]\nbudget = [3]\n"
        'methods = ["sspg", "ppo_residual", "pomo_residual"]\n'
        'inputs = { ppo_residual = ["team_gains"], pomo_residual = ["team_gains"] }\n'
        'train_timesteps = 100\nsymmetric_decoding = ["sspg", "pomo_residual"]\n'
    )
    cells = expand(load_spec("own", tmp_path), quick=True)
    keys = [cell_key(c) for c in cells]
    assert len(keys) == len(set(keys)) == 3 * 2 * 2  # 3 methods × 2 team sizes × 2 seeds
    decoded = {c["method"] for c in cells if c.get("decodings")}
    assert decoded == {"sspg", "pomo_residual"}
    assert all(c["decodings"] == ["single", "symmetric"] for c in cells if c.get("decodings"))
    # a method outside the sweep, or a grid that is not square, is refused when the spec is read
    for bad, message in (
        ('symmetric_decoding = ["rollout"]', "symmetric_decoding must list methods of the sweep"),
        ("width = 6", None),
    ):
        text = (tmp_path / "own.toml").read_text()
        if message is None:
            text, message = text.replace("width = 6", "width = 7"), "need a square grid"
        else:
            text = text.replace('symmetric_decoding = ["sspg", "pomo_residual"]', bad)
        (tmp_path / "bad.toml").write_text(text)
        with pytest.raises(ValueError, match=message):
            load_spec("bad", tmp_path)
