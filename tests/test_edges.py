"""Messages at the edges (issue 51, item 5): the study command's --help reads no learner, and its
--executor shows its choices as the other commands do."""

from __future__ import annotations

import subprocess
import sys

import pytest

from suite.study.__main__ import EXECUTORS, main


def test_help_imports_no_learner_and_no_torch():
    code = (
        "import sys\n"
        "from suite.study.__main__ import main\n"
        "try:\n    main(['--help'])\nexcept SystemExit:\n    pass\n"
        "heavy = sorted(m for m in ('torch', 'stable_baselines3', 'suite.methods', 'suite.env')"
        " if m in sys.modules)\n"
        "print('HEAVY', heavy)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert "HEAVY []" in out.stdout, out.stdout[-500:]
    assert "comparison" in out.stdout  # the studies are still listed


def test_executor_choices_read_as_argparse_choices(capsys):
    from suite.study.executors import EXECUTORS as RUNS

    assert tuple(EXECUTORS) == tuple(RUNS)  # the light copy cannot drift from the real one
    with pytest.raises(SystemExit) as stop:
        main(["--help"])
    assert stop.value.code == 0 and "--executor {local,ray}" in capsys.readouterr().out
    with pytest.raises(SystemExit) as stop:
        main(["regression", "--quick", "--executor", "dask"])
    err = capsys.readouterr().err
    assert stop.value.code == 2 and "invalid choice: 'dask' (choose from" in err


def test_the_progress_bar_draws_its_last_line_once_and_nothing_for_no_work(capsys):
    from suite.study.executors import execute

    assert list(execute(abs, [-1, -2, -3], progress=True, desc="t")) == [1, 2, 3]
    drawn = capsys.readouterr().err.replace("\r", "\n").splitlines()
    assert sum("3/3" in line for line in drawn) == 1, drawn
    assert list(execute(abs, [], progress=True, desc="t")) == []
    assert capsys.readouterr().err == ""  # no "0cell [00:00, ?cell/s]", twice or once


SLOW = """kind = "evaluate"
check = "comparison"
figure = "x"
claim = "x"
[world]
height = 10
width = 10
[quick]
seeds = 20
episodes = 200
robots = [3]
budget = [10]
methods = ["rollout", "sspg"]
"""


def _wait_for_workers(pid: int, workers: int, within: float = 120.0) -> None:
    """Until the command has its worker processes (its children, less the resource tracker),
    however loaded the machine is: an interrupt before they start tests something else."""
    import time
    from pathlib import Path

    children = Path(f"/proc/{pid}/task/{pid}/children")
    if not children.is_file():
        pytest.skip("no /proc children list on this machine")
    deadline = time.monotonic() + within
    while time.monotonic() < deadline:
        if len(children.read_text().split()) >= workers + 1:  # the workers and the tracker
            return
        time.sleep(0.2)
    raise AssertionError(f"the command started no {workers} workers in {within:.0f} s")


@pytest.mark.slow
@pytest.mark.parametrize("everyone", [False, True], ids=["the command", "its process group"])
def test_ctrl_c_with_two_workers_leaks_nothing(tmp_path, everyone):
    """Ctrl-C (SIGINT to the command, or to its whole process group as a terminal sends it) with
    --workers 2: exit 130, the resume line, and no "leaked semaphore objects" warning."""
    import os
    import signal
    import time

    (tmp_path / "studies").mkdir()
    (tmp_path / "studies" / "slow.toml").write_text(SLOW)
    cmd = [sys.executable, "-m", "suite.study", "slow", "--quick", "--workers", "2"]
    run = subprocess.Popen(
        cmd + ["--no-report", "--no-progress"], cwd=tmp_path, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True, start_new_session=True,
        # as from a terminal: a test run started in the background would pass SIGINT ignored
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # fmt: skip
    _wait_for_workers(run.pid, 2)
    time.sleep(3)  # the workers are in their first cells
    if everyone:
        os.killpg(run.pid, signal.SIGINT)
    else:
        run.send_signal(signal.SIGINT)
    _, err = run.communicate(timeout=120)
    assert run.returncode == 130, err[-2000:]
    assert "a rerun resumes from them" in err and "leaked semaphore" not in err, err[-2000:]


@pytest.mark.parametrize(
    ("error", "says"),
    [
        (OSError(28, "No space left on device"), "No space left on device (writing under"),
        (
            OSError(27, "File too large", "results/tiny/quick/rows.csv.xz"),
            "File too large: results",
        ),
    ],
    ids=["disk full", "file too large"],
)
def test_a_full_disk_names_the_folder_and_what_was_kept(tmp_path, monkeypatch, capsys, error, says):
    import suite.study.runner as runner

    monkeypatch.chdir(tmp_path)
    (tmp_path / "studies").mkdir()
    (tmp_path / "studies" / "tiny.toml").write_text(SLOW.replace("seeds = 20", "seeds = 1"))
    cells = tmp_path / "results" / "tiny" / "quick" / "cells"
    cells.mkdir(parents=True)
    (cells / "a.json").write_text("{}")

    def full(*args, **kwargs):
        raise error

    monkeypatch.setattr(runner, "run_study", full)
    assert main(["tiny", "--quick", "--no-progress"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: tiny: ") and says in err[0]
    assert "kept: 1 finished cell in " in err[0] and "a rerun resumes from" in err[0]
