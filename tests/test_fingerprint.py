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
    """Each method's evaluate cell's fingerprint (on the paper's input)."""
    fp.clear_cache()
    return {m: fp.method_fingerprint(m) for m in METHODS}


def kind_prints() -> dict[str, str]:
    """The fingerprint of a cell of each kind (with MF-LSTM-DQN)."""
    fp.clear_cache()
    kinds = ("evaluate", "convergence", "scaling", "protocol")
    return {
        k: fp.cell_fingerprint({"kind": k, "method": "mf_lstm_dqn", "world": {}}) for k in kinds
    }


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
    runner = set(fp.closure((fp.RUNNER, "suite.study.runners.evaluate")))
    for must in ("suite.study.cells", "suite.episodes", "suite.env.env", "suite.gp.conditioning"):
        assert must in runner
    for never in (
        "suite.study.figures",
        "suite.study.claims",
        "suite.study.report",
        "suite.study.spec",
        "suite.study.checks",
        "suite.study.runner",
        "suite.study.runners.convergence",
        "suite.style",
        "suite.labels",
        "suite.plotting",
        "suite.cli",
        "suite.evaluate",
        "suite.methods.plugins",
        "suite.methods.sspg",
    ):
        assert never not in runner, never
    rw = set(fp.closure((fp.RUNNER, "suite.study.runners.evaluate", fp.method_module("rw"))))
    assert rw - runner == {"suite.methods.rw"}
    assert {m for m in rw if m.startswith("suite.methods.")} == {
        "suite.methods.base",
        "suite.methods.rw",
        "suite.methods.symmetry",  # the runner's: an evaluate cell may decode symmetric starts
    }
    ppo = set(fp.closure((fp.RUNNER, fp.method_module("ppo"))))
    assert {"suite.methods.ppo", "suite.methods.sb3_common", "suite.vecenv"} <= ppo
    assert not {"suite.methods.imitation", "suite.methods.rollout"} & ppo  # plain PPO's own
    residual = set(fp.closure((fp.RUNNER, fp.method_module("ppo_residual"))))
    assert "suite.methods.ppo" in residual and "suite.methods.imitation" not in residual


LAZY = """\"\"\"A lazy heuristic: every robot always moves north when it can.\"\"\"

from suite.looks import Style
from suite.methods.base import Method, register


@register
class Lazy(Method):
    name = "lazy"
    display = "Lazy"
    summary = "always north when it can"
    style = Style("#777777", "-", "1")

    def act(self, env):
        return [0 if 0 in env.admissible(i) else env.admissible(i)[0] for i in range(env.n)]
"""


@pytest.mark.parametrize(
    "extension",
    [
        "a method, CONTRIBUTING's way",
        "an input",
        "an EnvConfig field with a default",
        "a learner option with a default",
        "a study of a new kind",
        "a new claim check",
        "a claim check",
    ],
)
def test_extending_the_suite_changes_no_fingerprint(package, extension):
    """Each way CONTRIBUTING.md says to extend the suite leaves every stored cell's
    fingerprint as it was (and, with ``test_keys``, its key)."""
    before, kinds, outputs = prints(), kind_prints(), _outputs()
    if extension == "a method, CONTRIBUTING's way":
        (package / "methods/lazy.py").write_text(LAZY)
        edit(package / "methods/__init__.py", "    rw,\n", "    lazy,\n    rw,\n")
    elif extension == "an input":
        edit(
            package / "env/inputs.py",
            'register_input(\n    ObsMode(\n        "team_gains",',
            'register_input(ObsMode("mine", label="mine", holds="h", note="n", '
            'look=InputLook(0, "-", "full"), patches=True))\n\n\n'
            'register_input(\n    ObsMode(\n        "team_gains",',
        )
    elif extension == "an EnvConfig field with a default":
        edit(
            package / "env/config.py",
            "    height: int = 19",
            "    wind: float = 0.0\n    height: int = 19",
        )
    elif extension == "a learner option with a default":
        edit(
            package / "methods/dqn.py",
            '        "learning_rate": 1e-3,',
            '        "learning_rate": 1e-3,\n        "new_option": 1,',
        )
    elif extension == "a study of a new kind":
        (package / "study/runners/mine.py").write_text("def run(cell):\n    return None\n")
        edit(
            package / "study/runners/__init__.py",
            '    "protocol":',
            '    "mine": "suite.study.runners.mine",\n    "protocol":',
        )
    elif extension == "a new claim check":
        (package / "study/checks/mine.py").write_text("def claims(rows):\n    return []\n")
        edit(package / "study/checks/__init__.py", "    ablation,\n", "    ablation,\n    mine,\n")
    else:
        edit(package / "study/checks/comparison.py", "def figures(", "LIMIT = 3\n\n\ndef figures(")
    assert prints() == before and kind_prints() == kinds
    if extension != "a claim check":  # a check's code does make the outputs of its studies
        assert _outputs() == outputs  # so no study's outputs are rebuilt either


def _outputs() -> str:
    """The outputs' fingerprint of the comparison study (``outputs_fingerprint``)."""
    from suite.study.spec import expand, load_spec

    fp.clear_cache()
    spec = load_spec("comparison")
    return fp.outputs_fingerprint(spec, expand(spec, quick=True))


def test_an_edit_to_a_figure_changes_the_outputs_fingerprint_only(package):
    before, outputs = prints(), _outputs()
    edit(package / "study/figures.py", "pad_inches=0.1)", "pad_inches=0.2)")
    assert prints() == before and _outputs() != outputs


def test_a_code_edit_in_the_gp_changes_every_fingerprint(package):
    before, kinds = prints(), kind_prints()
    edit(package / "gp/conditioning.py", "TINY = 1e-100", "TINY = 1e-99")
    after, kinds_after = prints(), kind_prints()
    assert all(after[m] != before[m] for m in METHODS)
    assert all(kinds_after[k] != kinds[k] for k in kinds)


def test_a_code_edit_in_a_kinds_runner_changes_that_kinds_fingerprints_only(package):
    before, kinds = prints(), kind_prints()
    edit(
        package / "study/runners/evaluate.py",
        '    """The rows of an ``evaluate`` cell."""',
        '    """The rows of an ``evaluate`` cell."""\n    assert cell',
    )
    after, kinds_after = prints(), kind_prints()
    assert all(after[m] != before[m] for m in METHODS)
    assert {k for k in kinds if kinds_after[k] != kinds[k]} == {"evaluate"}


def test_a_cell_depends_on_its_own_inputs_entry(package):
    """A cell's input is part of what it computes: cells of two inputs differ."""
    cell = {"kind": "evaluate", "method": "mf_lstm_dqn", "world": {"obs_mode": "paper"}}
    other = {**cell, "world": {"obs_mode": "local"}}
    assert fp.cell_fingerprint(cell) != fp.cell_fingerprint(other)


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


def test_keys_leave_defaults_out():
    """A cell's key hashes its settings without their defaults: a setting at its default and
    the same setting left out give one key; a new default kept by a stored cell's settings is
    caught by ``holds``; any value off its default gives another key."""
    from suite.env import EnvConfig
    from suite.study.keys import holds, minimal

    world = EnvConfig().to_dict()
    cell = {"study": "t", "kind": "evaluate", "method": "rw", "seed": 0, "world": world}
    assert cell_key(cell) == cell_key({**cell, "world": {}})
    assert minimal(cell) == {k: v for k, v in cell.items() if k != "world"}
    assert cell_key(cell) != cell_key({**cell, "world": {**world, "n_robots": 3}})
    new = {**cell, "world": {**world, "wind": 0.0}}  # a field added since, at its default
    defaults = {"world": {**world, "wind": 0.0}, "hyperparameters": {}, "meanfield": {}}
    assert minimal(new, defaults) == minimal(cell)
    assert holds(new, cell) and not holds({**cell, "seed": 1}, cell)
    assert not holds({**cell, "world": {**world, "nugget": 1.0}}, cell)  # a changed default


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
