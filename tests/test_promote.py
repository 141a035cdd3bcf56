"""``python -m suite.record promote`` moves a remake over the record only when every study is finished there
by this checkout's code; on a synthetic tree, both ways."""

import json
from pathlib import Path

import pytest

from suite.bench import FILES as BENCH_FILES
from suite.study.spec import record_studies

ROOT = Path(__file__).resolve().parents[1]
PRINT = "0123456789abcdef"
#: what "today's code" gives each study in the synthetic trees
EXPECTED = {name: PRINT for name in record_studies()}


def _tool():
    from suite.record import promote

    return promote


def _tree(root: Path, fingerprint=PRINT, skip=(), dirty=False):
    """An old record and a remake of every study (but ``skip``), each with one marked file."""
    for name in record_studies():
        old = root / "results" / name
        (old / "cells").mkdir(parents=True)
        (old / "cells" / "old.json").write_text("{}")
        (root / "reports" / f"{name}.html").parent.mkdir(exist_ok=True)
        (root / "reports" / f"{name}.html").write_text("old")
        new = root / "remake" / "results" / name
        (new / "cells").mkdir(parents=True)
        (new / "cells" / "new.json").write_text("{}")
        if name in skip:
            continue
        meta = {"scale": "paper", "git_dirty": dirty, "code_fingerprint": fingerprint}
        (new / "meta.json").write_text(json.dumps(meta))
        (new / "claims.json").write_text("[]")
        (root / "remake" / "reports").mkdir(exist_ok=True)
        for suffix in (".ipynb", ".html"):
            (root / "remake" / "reports" / f"{name}{suffix}").write_text("new")
    for folder in ("results/bench", "remake/results/bench", "results/notes"):
        (root / folder).mkdir(parents=True, exist_ok=True)
    for file in BENCH_FILES:
        (root / "results" / "bench" / file).write_text("old")
        (root / "remake" / "results" / "bench" / file).write_text("new")
    (root / "results" / "notes" / "kept.csv.gz").write_text("kept")


def test_a_finished_remake_replaces_the_record_and_keeps_what_it_does_not_make(tmp_path):
    tool = _tool()
    _tree(tmp_path)
    assert tool.problems(tmp_path, EXPECTED) == []
    tool.apply(tmp_path, EXPECTED)
    assert not (tmp_path / "remake").exists()
    for name in record_studies():
        cells = {p.name for p in (tmp_path / "results" / name / "cells").iterdir()}
        assert cells == {"new.json"}, "the old study's cells must go with it"
        assert (tmp_path / "reports" / f"{name}.html").read_text() == "new"
        assert (tmp_path / "reports" / f"{name}.ipynb").read_text() == "new"
    assert (tmp_path / "results" / "bench" / "env.csv").read_text() == "new"
    assert (tmp_path / "results" / "notes" / "kept.csv.gz").read_text() == "kept"


@pytest.mark.parametrize(
    "tree, reason",
    [
        (dict(skip=("comparison",)), "comparison: not finished (1 cells stored"),
        (dict(fingerprint="fedcba9876543210"), "made by other code than this checkout's"),
        (dict(dirty=True), "uncommitted changes"),
    ],
    ids=["unfinished", "other-code", "dirty"],
)
def test_an_unready_remake_is_refused_and_nothing_changes(tmp_path, tree, reason):
    tool = _tool()
    _tree(tmp_path, **tree)
    before = sorted((p.relative_to(tmp_path), p.read_bytes()) for p in tmp_path.rglob("*.*"))
    assert any(reason in p for p in tool.problems(tmp_path, EXPECTED)), tool.problems(
        tmp_path, EXPECTED
    )
    with pytest.raises(ValueError, match="cannot move yet"):
        tool.apply(tmp_path, EXPECTED)
    after = sorted((p.relative_to(tmp_path), p.read_bytes()) for p in tmp_path.rglob("*.*"))
    assert after == before


def test_mixed_code_versions_are_refused(tmp_path):
    tool = _tool()
    _tree(tmp_path)
    name = record_studies()[0]
    meta = tmp_path / "remake" / "results" / name / "meta.json"
    meta.write_text(json.dumps({**json.loads(meta.read_text()), "code_fingerprint": "x" * 16}))
    found = tool.problems(tmp_path, EXPECTED)
    assert any("made by other code" in p and name in p for p in found), found


def test_the_committed_remake_reports_what_it_lacks():
    """On this checkout: the remake in progress is not ready, or ready by this code."""
    if not (ROOT / "remake").is_dir():
        pytest.skip("no remake in progress")
    tool = _tool()
    found = tool.problems(ROOT, tool.expected_fingerprints())
    finished = [
        n for n in record_studies() if (ROOT / "remake/results" / n / "claims.json").is_file()
    ]
    unfinished = set(record_studies()) - set(finished)
    assert {p.split(":")[0] for p in found if "not finished" in p} == unfinished
