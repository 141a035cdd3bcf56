"""Exit codes and one-line messages a user can reach (issue 33, item 6): 2 for bad input, 1 for
the environment (a full disk, a read-only folder, a missing optional dependency), 130 when
interrupted, saying how many cells are stored and that a rerun resumes; no traceback."""

import errno
from pathlib import Path

import pytest

import suite.study.__main__ as study_cli
from suite.train import main as train_main


def _run(monkeypatch, capsys, tmp_path, raised):
    def fail(*args, **kwargs):
        cells = tmp_path / "r" / "tiny" / "quick" / "cells"
        cells.mkdir(parents=True, exist_ok=True)
        (cells / "a.json").write_text("{}")
        raise raised

    monkeypatch.setattr("suite.study.runner.run_study", fail)  # read when main runs
    code = study_cli.main(["tiny", "--quick", "--results", str(tmp_path / "r"), "--no-progress"])
    return code, capsys.readouterr().err


@pytest.fixture
def tiny(tmp_path, monkeypatch, tiny_spec):
    (tmp_path / "studies").mkdir()
    (tmp_path / "studies" / "tiny.toml").write_text(tiny_spec)
    monkeypatch.chdir(tmp_path)


def test_an_interrupted_study_exits_130_saying_what_is_kept(tiny, tmp_path, monkeypatch, capsys):
    code, err = _run(monkeypatch, capsys, tmp_path, KeyboardInterrupt())
    assert code == 130
    assert "interrupted: tiny: 1 finished cell stored in" in err and "rerun resumes" in err
    assert "Traceback" not in err


def test_a_full_disk_or_read_only_folder_exits_1_in_one_line(tiny, tmp_path, monkeypatch, capsys):
    for raised, words in (
        (OSError(errno.ENOSPC, "No space left on device", "/r/x.csv"), "No space left on device"),
        (PermissionError(errno.EROFS, "Read-only file system", "/r"), "Read-only file system"),
        (ImportError("executor 'ray' needs Ray: pip install 'ray'"), "needs Ray"),
    ):
        code, err = _run(monkeypatch, capsys, tmp_path, raised)
        assert code == 1 and words in err and err.count("\n") == 1, err


def test_a_refusal_is_one_line_without_the_usage_block(tiny, capsys):
    with pytest.raises(SystemExit) as stop:
        study_cli.main(["tiny", "--quick", "--seeds", "0"])
    err = capsys.readouterr().err
    assert stop.value.code == 2 and "seeds must be an integer ≥ 1" in err
    assert "usage:" not in err and err.count("\n") == 1


def test_train_refuses_a_learner_its_input_before_any_work(tmp_path, capsys):
    out = tmp_path / "x"
    with pytest.raises(SystemExit) as stop:
        train_main(["--method", "ppo_residual", "--timesteps", "500", "--out", str(out)])
    err = capsys.readouterr().err
    assert stop.value.code == 2 and "add --obs-mode team_gains" in err and "usage:" not in err
    assert not out.exists()


def test_evaluate_refuses_before_any_work(tmp_path, capsys):
    """A singular prior, a figure that is not PNG or PDF, and a stored episode from other start
    cells: one line each, exit 2, nothing written."""
    from suite.evaluate import main as evaluate_main

    out = tmp_path / "rows.csv"
    for args, words in (
        (["--method", "sspg", "--lengthscale", "1000", "--nugget", "1e-300"], "increase nugget"),
        (["--method", "sspg", "--figure", str(tmp_path / "i.txt")], "must end in .png or .pdf"),
    ):
        with pytest.raises(SystemExit) as stop:
            evaluate_main([*args, "--episodes", "1", "--out", str(out), "--no-progress"])
        err = capsys.readouterr().err
        assert stop.value.code == 2 and words in err and "Traceback" not in err
    model = tmp_path / "m"
    world = ["--height", "6", "--width", "6", "--robots", "2", "--budget", "4", "--starts", "fixed"]
    train_main(
        ["--method", "mf_lstm_dqn", "--episodes", "8", *world, "--start-seed", "3"]
        + ["--out", str(model), "--no-progress"]
    )
    capsys.readouterr()
    with pytest.raises(SystemExit) as stop:
        evaluate_main(
            ["--method", "mf_lstm_dqn", "--model", str(model / "model.zip")]
            + ["--solution", "best_episode", *world, "--start-seed", "4"]
            + ["--episodes", "1", "--out", str(out), "--no-progress"]
        )
    assert stop.value.code == 2 and "needs the same start cells" in capsys.readouterr().err
    assert not out.exists()


def test_an_unwritable_results_folder_or_a_missing_ray_is_refused_before_work(
    tiny, tmp_path, capsys, monkeypatch
):
    import importlib.util
    import os

    locked = tmp_path / "locked"
    locked.mkdir()
    real = os.access
    monkeypatch.setattr(os, "access", lambda p, mode: False if Path(p) == locked else real(p, mode))
    code = study_cli.main(["tiny", "--quick", "--results", str(locked / "r"), "--no-progress"])
    assert code == 1 and "is not writable" in capsys.readouterr().err
    assert not (locked / "r").exists()
    found = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda n, *a: None if n == "ray" else found(n, *a)
    )
    code = study_cli.main(
        ["tiny", "--quick", "--executor", "ray", "--results", str(tmp_path / "r")]
    )
    assert code == 1 and "needs Ray installed" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_a_second_run_into_one_results_folder_is_refused_naming_the_first(tiny, tmp_path, capsys):
    import subprocess
    import sys

    out = tmp_path / "r" / "tiny" / "quick"
    out.mkdir(parents=True)
    lock = out / ".lock"
    # another process holds the folder (filelock's lock, with its holder named beside it)
    script = (
        "import sys, time; from pathlib import Path; from suite.study.runner import folder_lock\n"
        "with folder_lock(Path(sys.argv[1]), 'tiny'):\n"
        "    print('held', flush=True); time.sleep(60)\n"
    )
    holder = subprocess.Popen(
        [sys.executable, "-c", script, str(out)], stdout=subprocess.PIPE, text=True
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        code = study_cli.main(
            ["tiny", "--quick", "--results", str(tmp_path / "r"), "--no-progress"]
        )
        err = capsys.readouterr().err
        assert code == 1 and f"is in use by run {holder.pid}" in err
        assert not (out / "cells").exists()  # nothing computed
    finally:
        holder.kill()
        holder.wait()
    # its process is gone: the system released its lock, so the folder is free again (a lock
    # file left behind holds nothing), and released at the end
    lock.write_text("left behind")
    args = ["tiny", "--quick", "--results", str(tmp_path / "r"), "--no-progress", "--no-report"]
    assert study_cli.main(args) == 0
    assert (out / "rows.csv.xz").is_file() and not lock.exists()


def test_the_small_messages_say_what_happened(tmp_path, capsys):
    """Issue 33, item 7: step() before reset(), a non-empty folder with no run, --model DIR, a
    rerunnable command in config.json, --overwrite replacing the old TensorBoard folder."""
    import json

    from suite.env import InfoSamplingEnv
    from suite.evaluate import main as evaluate_main

    env = InfoSamplingEnv(height=4, width=4, n_robots=2, budget=2)
    with pytest.raises(ValueError, match="no episode has started; call reset\\(\\) before step"):
        env.step({"robot_0": 0, "robot_1": 0})
    full = tmp_path / "full"
    full.mkdir()
    (full / "notes.txt").write_text("mine")
    world = ["--height", "5", "--width", "5", "--robots", "2", "--budget", "3"]
    with pytest.raises(SystemExit):
        train_main(["--method", "ppo", "--timesteps", "64", *world, "--out", str(full)])
    assert "is not empty (it holds no run)" in capsys.readouterr().err
    run = tmp_path / "run"
    args = ["--method", "ppo", "--timesteps", "64", *world, "--out", str(run), "--no-progress"]
    assert train_main(args) == 0
    old = run / "tensorboard" / "old_run"
    old.mkdir(parents=True)
    assert train_main([*args, "--overwrite"]) == 0
    assert not old.exists()
    assert "command" in json.loads((run / "config.json").read_text())["provenance"]
    with pytest.raises(SystemExit):
        evaluate_main(
            ["--method", "ppo", "--model", str(run), *world, "--out", str(tmp_path / "o")]
        )
    assert "is a folder; give the model file in it" in capsys.readouterr().err


def test_the_recorded_command_reruns_as_written(monkeypatch):
    import sys

    import suite
    from suite.provenance import command_line

    root = Path(suite.__file__).resolve().parent
    monkeypatch.setattr(sys, "argv", [str(root / "train.py"), "--method", "ppo"])
    assert command_line() == ["python", "-m", "suite.train", "--method", "ppo"]
    monkeypatch.setattr(sys, "argv", [str(root / "study" / "__main__.py"), "all"])
    assert command_line() == ["python", "-m", "suite.study", "all"]
    monkeypatch.setattr(sys, "argv", ["/elsewhere/tool.py", "x"])
    assert command_line() == ["tool.py", "x"]


def test_an_interrupted_report_leaves_the_previous_outputs_together(
    tiny, tmp_path, monkeypatch, tiny_spec
):
    """Issue 33, item 5: Ctrl-C while the report builds puts rows, meta, claims, figures and the
    report back as they were; the new cells stay stored."""
    import suite.study.report as report
    from suite.study.runner import run_study
    from suite.study.spec import load_spec

    kwargs = dict(quick=True, results_dir=tmp_path / "r", progress=False)
    out = run_study(
        "tiny", reports_dir=None, spec=load_spec("tiny", tmp_path / "studies"), **kwargs
    )
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    (tmp_path / "studies" / "tiny.toml").write_text(tiny_spec.replace("seeds = 2", "seeds = 3"))

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(report, "build_report", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_study(
            "tiny",
            reports_dir=tmp_path / "rep",
            spec=load_spec("tiny", tmp_path / "studies"),
            **kwargs,
        )
    after = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    assert after == before  # the previous outputs, all of them, as they were
    assert not (out / ".previous").exists()
    assert len(list((out / "cells").glob("*.json"))) > 0  # the new cells are kept


def test_a_full_disk_at_the_marker_leaves_no_orphan_rows(tmp_path, monkeypatch):
    import pandas as pd

    import suite.study.store as store

    cells = store.CellStore(tmp_path / "cells")

    def full(path, text):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(store, "write_text_atomic", full)
    with pytest.raises(OSError, match="No space left"):
        cells.write("abc", {"kind": "evaluate"}, pd.DataFrame({"x": [1]}), 1.0)
    assert list((tmp_path / "cells").iterdir()) == []
