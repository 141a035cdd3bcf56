"""Cells keyed to the computation: a cell's fingerprint follows the code its rows depend on, and
nothing else. Edits are made to a copy of the package, so the checkout is never touched."""

import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from suite.methods import METHODS
from suite.study import fingerprint as fp
from suite.study.keys import cell_key
from suite.study.store import STALE, CellStore

SUITE = Path(fp.__file__).resolve().parents[1]


@pytest.fixture()
def package(tmp_path, monkeypatch):
    """A copy of the ``suite`` sources that the fingerprint reads instead of the checkout's."""
    copy = tmp_path / "suite"
    shutil.copytree(SUITE, copy, ignore=shutil.ignore_patterns("__pycache__", "data", "studies"))
    monkeypatch.setattr(fp, "PACKAGE", copy)
    fp.clear_cache()
    yield copy
    fp.clear_cache()


def prints() -> dict[str, str]:
    fp.clear_cache()
    return {m: fp.method_fingerprint(m) for m in METHODS}


def edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text, f"{old!r} not in {path}"
    path.write_text(text.replace(old, new, 1))


def test_docstrings_comments_and_layout_do_not_count():
    source = 'def f(x):\n    """Doc."""\n    return x + 1  # one more\n'
    same = '# a comment\ndef f( x ):\n    "Other doc."\n\n    return (x\n            + 1)\n'
    assert fp.canonical_source(source) == fp.canonical_source(same)
    attribute = 'class C:\n    a: int = 1\n    """What a is."""\n'
    assert fp.canonical_source(attribute) == fp.canonical_source("class C:\n    a: int = 1\n")
    # what the code computes does count, constants included
    assert fp.canonical_source(source) != fp.canonical_source(source.replace("+ 1", "+ 2"))
    assert fp.canonical_source('x = "a"\n') != fp.canonical_source('x = "b"\n')


def test_a_cell_depends_on_the_runner_the_world_and_its_own_method_only():
    runner = set(fp.closure((fp.RUNNER,)))
    for must in ("suite.study.cells", "suite.episodes", "suite.env.env", "suite.gp.conditioning"):
        assert must in runner
    for never in (
        "suite.study.figures",
        "suite.study.claims",
        "suite.study.report",
        "suite.study.spec",
        "suite.study.checks",
        "suite.study.runner",
        "suite.style",
        "suite.labels",
        "suite.plotting",
        "suite.cli",
        "suite.evaluate",
    ):
        assert never not in runner, never
    rw = set(fp.closure((fp.RUNNER, fp.method_module("rw"))))
    assert rw - runner == {"suite.methods.rw"}
    assert not {m for m in rw if m.startswith("suite.methods.") and "base" not in m} - {
        "suite.methods.rw",
        "suite.methods.callbacks",
        "suite.methods.plugins",
        "suite.methods.symmetry",  # the runner's: an evaluate cell may decode symmetric starts
    }
    ppo = set(fp.closure((fp.RUNNER, fp.method_module("ppo_residual"))))
    assert {"suite.methods.ppo", "suite.methods.sb3_common", "suite.vecenv"} <= ppo


@pytest.mark.parametrize(
    "where", ["study/figures.py", "study/checks/comparison.py", "methods/rw.py"]
)
def test_a_docstring_or_comment_edit_changes_no_fingerprint(package, where):
    before = prints()
    path = package / where
    text = path.read_text()
    first_doc = text.index('"""') + 3
    path.write_text(text[:first_doc] + "An edited docstring. " + text[first_doc:])
    path.write_text(path.read_text() + "\n# an added comment\n")
    assert prints() == before


def test_a_code_edit_in_the_figures_changes_no_fingerprint(package):
    before = prints()
    edit(package / "study/figures.py", "pad_inches=0.1)", "pad_inches=0.2)")
    edit(package / "study/checks/comparison.py", "def figures(", "LIMIT = 3\n\n\ndef figures(")
    edit(package / "style.py", "DPI = 150", "DPI = 300")
    assert prints() == before


def test_a_code_edit_in_a_method_changes_that_methods_fingerprint_only(package):
    before = prints()
    edit(
        package / "methods/rw.py",
        "int(self.rng.choice(allowed))",
        "int(self.rng.choice(allowed[::-1]))",
    )
    after = prints()
    assert after["rw"] != before["rw"]
    assert {m: p for m, p in after.items() if m != "rw"} == {
        m: p for m, p in before.items() if m != "rw"
    }


def test_a_code_edit_in_the_world_changes_every_fingerprint(package):
    before = prints()
    edit(package / "env/rules.py", "GREEDY_TIE_TOL = 1e-12", "GREEDY_TIE_TOL = 1e-11")
    after = prints()
    assert all(after[m] != before[m] for m in METHODS)


def test_an_edit_to_a_shared_learner_module_changes_the_learners_only(package):
    before = prints()
    edit(package / "methods/sb3_common.py", 'MODEL_FILE = "model.zip"', 'MODEL_FILE = "m.zip"')
    after = prints()
    changed = {m for m in METHODS if after[m] != before[m]}
    assert changed == {m for m, c in METHODS.items() if c.learns}


def _store_with(tmp_path, methods):
    """A cell store holding one stored cell per method (rows made up: the check reads markers
    and checksums, not what the rows say)."""
    store = CellStore(tmp_path / "cells")
    cells = []
    for method in methods:
        cell = {"study": "t", "kind": "evaluate", "method": method, "seed": 0, "world": {}}
        key = cell_key(cell)
        store.write(key, cell, pd.DataFrame({"cell": [key], "objective": [1.0]}), 0.1)
        cells.append(cell)
    return store, cells, [cell_key(c) for c in cells]


def test_the_store_reruns_the_cells_of_the_edited_method_only(package, tmp_path):
    store, cells, keys = _store_with(tmp_path, ["rw", "sspg", "rollout"])
    assert store.todo(cells, keys) == []
    edit(package / "methods/rw.py", '"""Random waypoint', '"""Edited: random waypoint')
    edit(package / "study/checks/comparison.py", "def figures(", "LIMIT = 3\n\n\ndef figures(")
    fp.clear_cache()
    assert CellStore(store.folder).todo(cells, keys) == []
    edit(
        package / "methods/rw.py",
        "int(self.rng.choice(allowed))",
        "int(self.rng.choice(allowed[::-1]))",
    )
    fp.clear_cache()
    again = CellStore(store.folder)
    assert [c["method"] for c in again.todo(cells, keys)] == ["rw"]
    assert list(again.redone.values())[0].startswith(STALE)


def test_the_canonical_text_is_the_same_on_every_python(tmp_path):
    """The fingerprint does not depend on the Python that computes it: the canonical text of
    every module is the same on each interpreter found here (3.10 to 3.13)."""
    script = (
        "import ast, hashlib, sys, pathlib, importlib.util\n"
        f"spec = importlib.util.spec_from_file_location('fp', {str(SUITE / 'study/fingerprint.py')!r})\n"
        "fp = importlib.util.module_from_spec(spec); spec.loader.exec_module(fp)\n"
        f"root = pathlib.Path({str(SUITE)!r})\n"
        "h = hashlib.sha256()\n"
        "for p in sorted(root.rglob('*.py')):\n"
        "    h.update(fp.canonical_source(p.read_text(encoding='utf-8')).encode())\n"
        "print(h.hexdigest())\n"
    )
    found = {}
    for version in ("3.10", "3.11", "3.12", "3.13"):
        candidates = [shutil.which(f"python{version}")]
        candidates += sorted(map(str, Path.home().glob(f".pyenv/versions/{version}.*/bin/python")))
        for exe in filter(None, candidates):
            run = subprocess.run([exe, "-c", script], capture_output=True, text=True)
            if run.returncode == 0 and run.stdout.strip():
                found[version] = run.stdout.strip()
                break
    here = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    found["this"] = here.stdout.strip()
    assert len(found) >= 1 and len(set(found.values())) == 1, found
