"""Robustness: each failure of issue 10, reproduced, and refused or handled."""

import glob
import gzip
import json
import lzma
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import TINY_SPEC

from suite.env import EnvConfig, InfoSamplingEnv, world_batch
from suite.gp import ConditioningError
from suite.study import load_spec, run_study
from suite.study.executors import ItemFailed, execute
from suite.study.table import load_rows

SPEC = TINY_SPEC


# ------------------------------------------------------------------------------ env and batch
def test_posterior_variance_inside_lookahead_sees_the_plan_and_rolls_back():
    cfg = EnvConfig(height=6, width=6, n_robots=2, budget=4, starts=((0, 0), (5, 5)))
    env = InfoSamplingEnv(cfg)
    env.reset(seed=0)
    before = env.posterior_variance()
    with env.lookahead() as plan:
        plan.place(0, 2)  # robot 0 east, to (0, 1)
        inside = env.posterior_variance()
        plan.place(1, 0)  # still plannable after the read
        planned_objective, planned_mask = env.objective(), env.visited_mask()
    assert inside[0, 1] == 0.0 and before[0, 1] > 0
    assert planned_mask[0, 1] and not env.visited_mask()[0, 1]
    assert planned_objective > env.objective() == 0.0
    moved = InfoSamplingEnv(cfg)
    moved.reset(seed=0)
    moved._state.visit(1)  # the same visit, made for real
    np.testing.assert_allclose(inside, moved.posterior_variance(), atol=1e-12)
    np.testing.assert_array_equal(env.posterior_variance(), before)  # rolled back
    env.step({"robot_0": 4, "robot_1": 0})  # and the episode goes on


@pytest.mark.parametrize("lengthscale", [0.7, 1.0, 1.5, 2.0])
def test_visited_cells_stay_exactly_zero_inside_a_lookahead(lengthscale):
    cfg = EnvConfig(
        height=6,
        width=6,
        n_robots=2,
        budget=3,
        starts=((0, 0), (5, 5)),
        obs_mode="global",
        lengthscale=lengthscale,
    )
    env = InfoSamplingEnv(cfg)
    env.reset(seed=0)
    env.step({"robot_0": 2, "robot_1": 0})
    with env.lookahead() as plan:
        plan.place(0, 2)
        var = env.posterior_variance()
        assert (var[env.visited_mask()] == 0.0).all()
        assert (
            np.isfinite(env.posterior_std()).all() and np.isfinite(env._observation_array()).all()
        )


def test_vectorised_batch_checks_variances_as_the_env_does(monkeypatch):
    cfg = EnvConfig(height=5, width=5, n_robots=2, budget=3, obs_mode="local")
    batch = world_batch(cfg, 2)
    assert batch.vectorised
    batch.reset([0, 1])
    real = type(batch._state).posterior_variance

    def visited_slightly_negative(self):
        var = real(self).copy()
        var[self.visited.reshape(var.shape)] = -1e-18  # rounding on visited cells
        return var

    monkeypatch.setattr(type(batch._state), "posterior_variance", visited_slightly_negative)
    obs, _, _ = batch.step(np.zeros((2, 2), dtype=int))
    assert not np.isnan(obs).any()

    def unvisited_negative(self):
        var = real(self).copy()
        var[~self.visited.reshape(var.shape)] = -1e-9
        return var

    monkeypatch.setattr(type(batch._state), "posterior_variance", unvisited_negative)
    with pytest.raises(ConditioningError, match="not positive at"):
        batch.step(np.zeros((2, 2), dtype=int))


@pytest.mark.parametrize("method", ["dqn", "mf_lstm_dqn", "ppo", "qrdqn", "recurrent_ppo"])
def test_training_without_an_output_folder_leaves_nothing_in_the_temp_dir(
    method, tmp_path, monkeypatch
):
    from suite.methods import METHODS

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    cfg = EnvConfig(height=5, width=5, n_robots=2, budget=3)
    METHODS[method].train(cfg, {"episodes": 3}, seed=0)
    left = [p.name for p in tmp_path.iterdir() if not p.name.startswith("torchinductor_")]
    assert glob.glob(str(tmp_path / "SB3-*")) == [] and left == []  # (torch's own cache is kept)


# ------------------------------------------------------------------------------------ studies
@pytest.mark.parametrize("name", ["../x", "/abs/x", "a/b", "x.y", "", "é"])
def test_a_study_name_is_a_plain_name(name, tmp_path):
    (tmp_path / "ok.toml").write_text(SPEC)
    with pytest.raises(ValueError, match="letters, digits and underscores"):
        load_spec(name, tmp_path)


@pytest.mark.parametrize(
    "old, new, message",
    [
        ("episodes = 2", "episodes = 0", r"\[paper\] episodes must be an integer ≥ 1, got 0"),
        ("seeds = 2", "seeds = 2.7", r"seeds must be an integer ≥ 1, got 2.7"),
        ("episodes = 2", "episodes = 2\nstages = [0]", r"stages must be a list of integers ≥ 1"),
        ("episodes = 2", "episodes = 2\nrobots = [2, 0]", r"robots must be a list of integers"),
        ("episodes = 2", "episodes = 2\nbudget_pct = [150]", r"budget_pct must be numbers in"),
        ("episodes = 2", "episodes = 2\ntrain_timesteps = -5", r"train_timesteps must be"),
    ],
)
def test_bad_sweep_values_are_refused_when_the_spec_is_read(old, new, message, tmp_path):
    (tmp_path / "bad.toml").write_text(SPEC.replace(old, new, 1))
    with pytest.raises(ValueError, match=message):
        load_spec("bad", tmp_path)


def test_a_single_robot_count_is_a_sweep_of_one(tmp_path):
    (tmp_path / "one.toml").write_text(SPEC.replace("episodes = 2", "episodes = 2\nrobots = 3", 1))
    from suite.study import expand

    assert {c["world"]["n_robots"] for c in expand(load_spec("one", tmp_path), quick=False)} == {3}


def test_a_toml_error_names_the_file(tmp_path):
    (tmp_path / "broken.toml").write_text(SPEC + "\n[paper\n")
    with pytest.raises(ValueError, match=r"broken.toml: not valid TOML"):
        load_spec("broken", tmp_path)


# ---------------------------------------------------------------------------------- executors
def _dies(item):
    if item == 3:
        os._exit(9)  # as the kernel's OOM killer would end it
    time.sleep(0.3)
    return item


def test_a_dead_worker_is_reported_as_such(tmp_path):
    from suite.study.executors import WorkerDied

    with pytest.raises(WorkerDied, match="a worker process died") as info:
        list(execute(_dies, list(range(6)), workers=2, progress=False))
    assert 3 in info.value.unfinished


def test_a_cell_key_that_looks_like_a_number_stays_a_key(tmp_path, monkeypatch):

    import suite.study.store as store_module
    from suite.study.store import CellStore

    monkeypatch.setattr(store_module, "cell_key", lambda cell: cell["k"])  # keys chosen here

    store = CellStore(tmp_path / "cells")
    for key in ("4e88510255179688", "595349293026e226", "0000000000001234"):
        rows = pd.DataFrame({"study": ["s"], "cell": [key], "value": [1.5]})
        store.write(key, {"k": key}, rows, 0.1)
        assert store.check(key, {"k": key}) is None
        assert store.read(key)[0]["cell"].tolist() == [key]


def test_non_ascii_rows_verify_under_an_ascii_locale(tmp_path):
    """Rows are written and hashed as UTF-8 whatever the locale (here plain ASCII, no UTF-8 mode)."""
    script = (
        "import sys, pandas as pd\n"
        "import suite.study.store as s\n"
        "s.cell_key = lambda cell: 'abc'\n"
        "store = s.CellStore(__import__('pathlib').Path(sys.argv[1]))\n"
        "rows = pd.DataFrame({'study': ['s'], 'cell': ['abc'], 'label': ['MF \\u00d7 \\u2265']})\n"
        "store.write('abc', {'k': 1}, rows, 0.1)\n"
        "print(store.check('abc', {'k': 1}), store.read('abc')[0]['label'][0] == 'MF \\u00d7 \\u2265')\n"
    )
    env = dict(os.environ, LC_ALL="C", LANG="C", PYTHONCOERCECLOCALE="0", PYTHONUTF8="0")
    out = subprocess.run(
        [sys.executable, "-X", "utf8=0", "-c", script, str(tmp_path / "cells")],
        env=env,
        capture_output=True,
        text=True,
        encoding="utf-8",
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["None", "True"]


def _slow_or_failing(item):
    if item == 2:
        raise RuntimeError("cell 2 is broken")
    time.sleep(0.5 if item < 4 else 300)
    return item


@pytest.mark.parametrize("workers", [1, 2])
def test_the_first_failing_item_stops_the_run_and_is_named(workers):
    start = time.perf_counter()
    got = []
    with pytest.raises(ItemFailed, match="item 2 failed: RuntimeError: cell 2 is broken") as info:
        for result in execute(_slow_or_failing, list(range(8)), workers=workers, progress=False):
            got.append(result)
    assert info.value.index == 2
    assert time.perf_counter() - start < 100  # the 300 s items never ran to the end
    assert set(got) <= {0, 1, 3}


def test_a_failing_cell_is_named_and_the_finished_cells_are_kept(tmp_path, monkeypatch):
    import suite.study.runner as runner
    from suite.study.cells import run_cell

    (tmp_path / "one.toml").write_text(SPEC)
    calls = []

    def flaky(cell):
        calls.append(cell["method"])
        if cell["method"] == "sspg" and cell["seed"] == 1:
            raise ValueError("boom")
        return run_cell(cell)

    monkeypatch.setattr(runner, "run_cell", flaky)
    spec = load_spec("one", tmp_path)
    kwargs = dict(
        quick=True, results_dir=tmp_path / "r", reports_dir=None, progress=False, spec=spec
    )
    with pytest.raises(
        runner.CellFailed,
        match=r"\(sspg, seed 1, 2 robots, obs_mode 'paper'\) failed: ValueError: boom",
    ):
        run_study("one", **kwargs)
    kept = sorted((tmp_path / "r" / "one" / "quick" / "cells").glob("*.json"))
    assert len(kept) == len(calls) - 1
    monkeypatch.setattr(runner, "run_cell", run_cell)
    out = run_study("one", **kwargs)
    assert json.loads((out / "meta.json").read_text())["cells_run_now"] == 4 - len(kept)


def _children(pid):
    out = []
    for stat in glob.glob("/proc/[0-9]*/stat"):
        try:
            fields = Path(stat).read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.split("/")[2]))
    return out


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
def test_killing_the_parent_leaves_no_workers(tmp_path):
    slow = SPEC.replace("episodes = 2", "episodes = 200").replace("height = 6", "height = 12")
    slow = slow.replace("width = 6", "width = 12").replace("budget = 4", "budget = 10")
    (tmp_path / "slow.toml").write_text(slow)
    cmd = [
        sys.executable,
        "-m",
        "suite.study",
        "slow",
        "--studies",
        str(tmp_path),
        "--results",
        str(tmp_path / "r"),
        "--workers",
        "2",
        "--no-report",
        "--no-progress",
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 60
    workers = []
    while time.time() < deadline and len(workers) < 2:
        time.sleep(0.2)
        workers = [
            p for p in _children(proc.pid) if "spawn_main" in Path(f"/proc/{p}/cmdline").read_text()
        ]
    assert len(workers) >= 2, "the pool started"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    deadline = time.time() + 15
    while time.time() < deadline and any(Path(f"/proc/{p}").exists() for p in workers):
        time.sleep(0.2)
    alive = [
        p
        for p in workers
        if Path(f"/proc/{p}").exists() and "Z" not in Path(f"/proc/{p}/stat").read_text().split()[2]
    ]
    assert alive == []


def test_a_quick_run_never_touches_the_paper_scale_record(tmp_path):
    (tmp_path / "two.toml").write_text(
        SPEC.replace("seeds = 2\nepisodes = 2", "seeds = 1\nepisodes = 1", 1)
    )
    spec = load_spec("two", tmp_path)
    results, reports = tmp_path / "results", tmp_path / "reports"
    paper = run_study(
        "two", quick=False, results_dir=results, reports_dir=reports, progress=False, spec=spec
    )
    record = {p: p.read_bytes() for p in [*paper.glob("*.*"), *reports.glob("*.*")]}
    assert paper == results / "two" and (reports / "two.html").is_file()
    quick = run_study(
        "two", quick=True, results_dir=results, reports_dir=reports, progress=False, spec=spec
    )
    assert quick == results / "two" / "quick" and (reports / "quick" / "two.html").is_file()
    assert {p: p.read_bytes() for p in record} == record


# ---------------------------------------------------------------------------------- cell store
@pytest.fixture
def finished(tmp_path):
    """A finished quick study of 4 cells, and a function that reruns it."""
    (tmp_path / "one.toml").write_text(SPEC)
    spec = load_spec("one", tmp_path)

    def rerun(**extra):
        out = run_study(
            "one",
            quick=True,
            results_dir=tmp_path / "r",
            reports_dir=None,
            progress=False,
            spec=spec,
            **extra,
        )

        return json.loads((out / "meta.json").read_text()), load_rows(out)

    meta, rows = rerun()
    assert meta["cells_run_now"] == 4
    return tmp_path / "r" / "one" / "quick" / "cells", rerun, rows


def _same(a, b):
    cols = [c for c in a.columns if c not in ("episode_seconds", "train_seconds")]
    return a[cols].equals(b[cols])


def _table_damage(home, damage):
    """Damage one study's table or manifest as ``damage`` says; the keys of the cells it
    damaged."""
    table, manifest = home / "rows.csv.xz", home / "cells.json"
    text = lzma.decompress(table.read_bytes()).decode()
    lines = text.split("\n")[:-1]
    doc = json.loads(manifest.read_text())
    entries = doc["cells"]
    first = 1 + entries[0]["rows"]  # the first line of the second cell's block
    if damage == "cut mid-row":  # a row of the second cell loses its end
        lines[first] = lines[first][:-10]
        hit = [entries[1]["key"]]
    elif damage == "byte flipped":
        at = lines[first].index(",", 30) + 1
        lines[first] = (
            lines[first][:at] + ("1" if lines[first][at] != "1" else "2") + lines[first][at + 1 :]
        )
        hit = [entries[1]["key"]]
    elif damage == "rows swapped between cells":
        lines[1], lines[first] = lines[first], lines[1]
        hit = [entries[0]["key"], entries[1]["key"]]
    elif damage == "a row lost":
        del lines[first]
        hit = [entries[1]["key"]]  # its block is short; the others are found by their key
    elif damage == "manifest entry of another cell":
        entries[2]["cell"] = entries[3]["cell"]
        hit = [entries[2]["key"]]
    else:  # "table emptied"
        table.write_bytes(b"")
        return [e["key"] for e in entries]
    table.write_bytes(lzma.compress(("\n".join(lines) + "\n").encode()))
    manifest.write_text(json.dumps(doc))
    return hit


@pytest.mark.parametrize(
    "damage",
    [
        "cut mid-row",
        "byte flipped",
        "rows swapped between cells",
        "a row lost",
        "manifest entry of another cell",
        "table emptied",
    ],
)
def test_a_damaged_cell_is_reported_and_run_again(finished, damage, capsys):
    store, rerun, rows = finished
    assert not list(store.glob("*.json"))  # the table holds every finished cell
    hit = _table_damage(store.parent, damage)
    capsys.readouterr()
    meta, again = rerun()
    assert meta["cells_run_now"] == len(hit) and sorted(meta["cells_redone"]) == sorted(hit)
    err = capsys.readouterr().err
    assert all(f"cell {key}" in err for key in hit)
    assert _same(again, rows)  # the same rows as before the damage, no duplicates, no gaps
    assert not again.duplicated(subset=["cell", "episode", "robot"]).any()


@pytest.mark.parametrize(
    "damage",
    [
        "cut mid-row",
        "swapped with another cell's",
        "emptied rows",
        "emptied marker",
        "marker of another cell",
    ],
)
def test_a_damaged_cell_of_the_working_area_is_reported_and_run_again(tmp_path, damage):
    """The working area (a run's cells before they are packed into the table): each damage
    found by the store's check."""
    from suite.study import expand
    from suite.study.cells import run_cell
    from suite.study.keys import cell_key
    from suite.study.store import CellStore

    (tmp_path / "one.toml").write_text(SPEC)
    cells = expand(load_spec("one", tmp_path), quick=True)[:2]
    store = CellStore(tmp_path / "cells")
    keys = [cell_key(c) for c in cells]
    for key, cell in zip(keys, cells):
        _, rows, wall = run_cell(cell)
        store.write(key, cell, rows, wall)
    assert [store.check(k, c) for k, c in zip(keys, cells)] == [None, None]
    target, other = (tmp_path / "cells" / f"{k}.csv.gz" for k in keys)
    marker, other_marker = (tmp_path / "cells" / f"{k}.json" for k in keys)
    if damage == "cut mid-row":
        text = gzip.decompress(target.read_bytes()).decode()
        target.write_bytes(gzip.compress(text[: len(text) - 40].encode(), mtime=0))
    elif damage == "swapped with another cell's":
        target.write_bytes(other.read_bytes())
    elif damage == "emptied rows":
        target.write_text("")
    elif damage == "emptied marker":
        marker.write_text("")
    else:
        marker.write_bytes(other_marker.read_bytes())
    why = CellStore(tmp_path / "cells").check(keys[0], cells[0])
    assert why is not None and why.startswith(("damaged", "mismatched")), why
    assert CellStore(tmp_path / "cells").check(keys[1], cells[1]) is None


def test_a_cell_made_by_other_code_is_rerun_unless_reused_on_purpose(finished, monkeypatch):
    import suite.study.store as store_module

    _, rerun, rows = finished
    assert rerun()[0]["cells_run_now"] == 0  # same code: every cell reused
    monkeypatch.setattr(store_module, "cell_fingerprint", lambda cell: "0123456789abcdef")
    meta, _ = rerun(reuse_stale=True)
    assert meta["cells_run_now"] == 0 and len(meta["stale_cells_reused"]) == 4
    meta, again = rerun()
    assert meta["cells_run_now"] == 4
    assert all("made by other code" in why for why in meta["cells_redone"].values())
    assert _same(again, rows)


def test_update_baseline_only_for_the_shipped_regression_at_full_scale(tmp_path, capsys):
    from suite.study.__main__ import main

    (tmp_path / "regression.toml").write_text(SPEC)
    for args, message in [
        (
            ["regression", "--update-baseline", "--studies", str(tmp_path)],
            "only for the shipped regression",
        ),
        (["regression", "--update-baseline", "--quick"], "not with --quick"),
        (["regression", "--update-baseline", "--seeds", "3"], "recorded from 10 seeds"),
        (["one", "--update-baseline", "--studies", str(tmp_path)], "study must be one of"),
    ]:
        with pytest.raises(SystemExit) as info:
            main(args + ["--results", str(tmp_path / "r"), "--no-progress"])
        assert info.value.code == 2
        assert message in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_a_report_reads_its_own_results_after_both_folders_move(tmp_path):
    import shutil

    import nbformat

    from suite.study.report import execute_notebook

    (tmp_path / "one.toml").write_text(SPEC)
    spec = load_spec("one", tmp_path)
    home = tmp_path / "home"
    run_study(
        "one", results_dir=home / "results", reports_dir=home / "reports", progress=False, spec=spec
    )
    moved = tmp_path / "moved"
    shutil.copytree(home, moved)
    shutil.rmtree(home)
    rows = moved / "results" / "one" / "rows.csv.xz"
    pd.read_csv(rows).iloc[:2].to_csv(rows, index=False)
    nb = nbformat.read(moved / "reports" / "one.ipynb", as_version=4)
    execute_notebook(nb, moved / "reports")
    printed = "".join(
        o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.outputs
    )
    assert printed.startswith("2 rows")  # the moved copy's (edited) rows, not the original's
    assert not [
        o for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "error"
    ]


# ------------------------------------------------------------------------------------ inputs
def test_a_world_too_big_for_memory_is_refused_with_the_estimate(monkeypatch):
    import suite.env.config as config_module

    monkeypatch.setattr(config_module, "machine_memory", lambda: 2**30)
    with pytest.raises(
        ValueError, match=r"needs about [0-9.]+ GiB .* more than this machine's 1.0 GiB"
    ):
        EnvConfig(height=100, width=100, n_robots=50)
    EnvConfig(height=19, width=19, n_robots=7)  # a few MiB
    assert EnvConfig(height=64, width=64, n_robots=100, budget=16).memory_estimate() < 400 * 2**20


def _cli(main, args, capsys):
    with pytest.raises(SystemExit) as info:
        main(args)
    assert info.value.code == 2
    return capsys.readouterr().err


@pytest.fixture(scope="module")
def ppo_global(tmp_path_factory):
    from suite.train import main as train_main

    out = tmp_path_factory.mktemp("ppo") / "run"
    train_main(
        [
            "--method",
            "ppo",
            "--height",
            "6",
            "--width",
            "6",
            "--robots",
            "2",
            "--budget",
            "3",
            "--obs-mode",
            "global",
            "--timesteps",
            "1",
            "--out",
            str(out),
            "--no-progress",
        ]
    )
    return out


def test_timesteps_record_what_was_trained(ppo_global):
    info = json.loads((ppo_global / "config.json").read_text())
    assert info["timesteps_requested"] == 1 and info["timesteps"] >= 128  # one whole rollout


def test_models_are_refused_in_worlds_they_do_not_fit(ppo_global, tmp_path, capsys):
    import shutil

    from suite.evaluate import main as evaluate_main

    base = ["--robots", "2", "--budget", "3", "--episodes", "1", "--no-progress"]
    model = str(ppo_global / "model.zip")
    err = _cli(
        evaluate_main,
        [
            "--method",
            "ppo",
            "--model",
            model,
            "--height",
            "4",
            "--width",
            "9",
            "--obs-mode",
            "global",
            "--out",
            str(tmp_path / "a.csv"),
            *base,
        ],
        capsys,
    )
    assert "global map of 6×6 cells; this world is 4×9" in err
    err = _cli(
        evaluate_main,
        [
            "--method",
            "ppo",
            "--model",
            model,
            "--height",
            "6",
            "--width",
            "6",
            "--obs-mode",
            "local",
            "--out",
            str(tmp_path / "a.csv"),
            *base,
        ],
        capsys,
    )
    assert "trained with obs_mode='global'" in err
    err = _cli(
        evaluate_main,
        [
            "--method",
            "dqn",
            "--model",
            model,
            "--height",
            "6",
            "--width",
            "6",
            "--obs-mode",
            "global",
            "--out",
            str(tmp_path / "a.csv"),
            *base,
        ],
        capsys,
    )
    assert "was trained by 'ppo', not 'dqn'" in err
    bare = tmp_path / "bare"
    bare.mkdir()
    shutil.copy(model, bare / "model.zip")  # no config.json beside it: the zip says what it is
    err = _cli(
        evaluate_main,
        [
            "--method",
            "dqn",
            "--model",
            str(bare / "model.zip"),
            "--height",
            "6",
            "--width",
            "6",
            "--obs-mode",
            "global",
            "--out",
            str(tmp_path / "a.csv"),
            *base,
        ],
        capsys,
    )
    assert "was trained by 'ppo', not 'dqn'" in err
    junk = tmp_path / "junk.zip"
    junk.write_text("not a zip")
    for method in ("ppo", "mf_lstm_dqn"):
        err = _cli(
            evaluate_main,
            [
                "--method",
                method,
                "--model",
                str(junk),
                "--height",
                "6",
                "--width",
                "6",
                "--out",
                str(tmp_path / "a.csv"),
                *base,
            ],
            capsys,
        )
        assert "is not a" in err and "model" in err and "Traceback" not in err
    assert not (tmp_path / "a.csv").exists()


def test_best_episode_needs_the_same_world(tmp_path):
    from suite.methods import METHODS

    cfg = EnvConfig(height=6, width=6, n_robots=2, budget=3, starts="fixed")
    learner = METHODS["mf_lstm_dqn"].train(cfg, {"episodes": 4}, seed=0, out_dir=tmp_path / "mf")
    path = tmp_path / "mf" / "model.zip"
    METHODS["mf_lstm_dqn"].load(path, cfg, solution="best_episode")  # the same world: fine
    for other in (cfg.replace(budget=5), cfg.replace(height=7), cfg.replace(n_robots=3)):
        with pytest.raises(ValueError, match="'best_episode' needs the same world"):
            METHODS["mf_lstm_dqn"].load(path, other, solution="best_episode")
    del learner


def test_outputs_are_never_replaced_without_overwrite(ppo_global, tmp_path, capsys):
    from suite.evaluate import main as evaluate_main
    from suite.train import main as train_main

    out = tmp_path / "rows.csv"
    out.write_text("keep me")
    base = [
        "--method",
        "rw",
        "--height",
        "5",
        "--width",
        "5",
        "--robots",
        "2",
        "--budget",
        "2",
        "--episodes",
        "1",
        "--no-progress",
    ]
    assert "exists; give another path, or --overwrite" in _cli(
        evaluate_main, [*base, "--out", str(out)], capsys
    )
    assert out.read_text() == "keep me"
    same = tmp_path / "x.csv"
    assert "is also --out" in _cli(
        evaluate_main, [*base, "--out", str(same), "--figure", str(same)], capsys
    )
    assert evaluate_main([*base, "--out", str(out), "--overwrite"]) == 0
    assert out.read_text().startswith("method,")
    stamp = (ppo_global / "model.zip").stat().st_mtime_ns
    err = _cli(
        train_main,
        [
            "--method",
            "ppo",
            "--height",
            "6",
            "--width",
            "6",
            "--robots",
            "2",
            "--budget",
            "3",
            "--timesteps",
            "1",
            "--out",
            str(ppo_global),
        ],
        capsys,
    )
    assert "already holds a run" in err
    assert (ppo_global / "model.zip").stat().st_mtime_ns == stamp
