"""Exit codes and one-line messages a user can reach (issue 33, item 6): 2 for bad input, 1 for
the environment (a full disk, a read-only folder, a missing optional dependency), 130 when
interrupted, saying how many cells are stored and that a rerun resumes; no traceback."""

import errno

import pytest

import suite.study.__main__ as study_cli
from suite.train import main as train_main


def _run(monkeypatch, capsys, tmp_path, raised):
    def fail(*args, **kwargs):
        cells = tmp_path / "r" / "tiny" / "quick" / "cells"
        cells.mkdir(parents=True, exist_ok=True)
        (cells / "a.json").write_text("{}")
        raise raised

    monkeypatch.setattr(study_cli, "run_study", fail)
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
