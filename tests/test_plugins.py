"""Methods from outside the suite: the ``mfis_suite.methods`` entry-point group."""

import os
import subprocess
import sys
import textwrap

import pandas as pd
import pytest

from suite.env import EnvConfig
from suite.evaluate import evaluate
from suite.methods import METHODS, load_plugins

PLUGIN = textwrap.dedent(
    '''
    from suite.methods import Method


    class Stay(Method):
        """Every robot moves north (off the grid it stays): a method from another package."""

        name = "stay_north"
        summary = "every robot moves north, from a plugin"

        def act(self, env, observations):
            return {agent: 0 for agent in env.agents}
    '''
)


def _install(folder, entry_points: str, module: str = PLUGIN) -> None:
    """A minimal installed distribution: a module and a dist-info with entry points."""
    (folder / "north_plugin.py").write_text(module)
    info = folder / "north_plugin-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: north-plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[mfis_suite.methods]\n{entry_points}\n")


@pytest.fixture
def plugin_path(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(tmp_path))
    yield tmp_path
    METHODS.pop("stay_north", None)
    sys.modules.pop("north_plugin", None)


def test_a_plugin_method_is_registered_and_evaluates(plugin_path):
    _install(plugin_path, "stay_north = north_plugin:Stay")
    assert load_plugins(path=[str(plugin_path)]) == ["stay_north"]
    cfg = EnvConfig(height=5, width=5, n_robots=2, budget=3)
    rows = evaluate(cfg, "stay_north", episodes=2, seed=0)
    assert set(rows["method"]) == {"stay_north"} and len(rows) == 2 * 2
    assert isinstance(rows, pd.DataFrame) and (rows["objective"] >= 0).all()


@pytest.mark.slow
def test_a_plugin_is_seen_by_the_command_line(plugin_path, tmp_path):
    _install(plugin_path, "stay_north = north_plugin:Stay")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(plugin_path), os.getcwd()])}
    out = tmp_path / "rows.csv"
    cmd = [sys.executable, "-m", "suite.evaluate", "--method", "stay_north", "--height", "5"]
    cmd += ["--width", "5", "--robots", "2", "--budget", "3", "--episodes", "1", "--no-progress"]
    result = subprocess.run(cmd + ["--out", str(out)], env=env, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert set(pd.read_csv(out)["method"]) == {"stay_north"}
    help_text = subprocess.run(
        [sys.executable, "-m", "suite.evaluate", "--help"], env=env, capture_output=True, text=True
    ).stdout
    assert "every robot moves north, from a plugin" in help_text


@pytest.mark.parametrize(
    ("entry", "message"),
    [
        ("stay_north = no_such_module:Stay", "No module named 'no_such_module'"),
        ("other_name = north_plugin:Stay", "must be the method's name"),
        ("stay_north = north_plugin:PLUGIN_CONSTANT", "must name a Method subclass"),
    ],
)
def test_a_broken_plugin_is_named_in_a_warning_and_left_out(plugin_path, entry, message):
    _install(plugin_path, entry, PLUGIN + "\nPLUGIN_CONSTANT = 3\n")
    with pytest.warns(RuntimeWarning, match="method plugin not loaded") as caught:
        assert load_plugins(path=[str(plugin_path)]) == []
    assert message in str(caught[0].message) and entry.split(" =")[0] in str(caught[0].message)
    assert "other_name" not in METHODS


def test_installing_a_plugin_stales_no_stored_cell_and_fingerprints_its_own(plugin_path):
    """A plugin's method joins the registry without changing any other cell's fingerprint; its
    own cells' fingerprint holds its module's source (edit it, and only its cells change)."""
    from suite.study import fingerprint as fp

    def prints():
        fp.clear_cache()
        return {m: fp.method_fingerprint(m) for m in METHODS}

    before = prints()
    _install(plugin_path, "stay_north = north_plugin:Stay")
    assert load_plugins(path=[str(plugin_path)]) == ["stay_north"]
    after = prints()
    assert {m: p for m, p in after.items() if m != "stay_north"} == before
    edited = PLUGIN.replace("{agent: 0 for", "{agent: 4 for")
    (plugin_path / "north_plugin.py").write_text(edited)
    fp.clear_cache()
    again = prints()
    assert again["stay_north"] != after["stay_north"]
    assert {m: p for m, p in again.items() if m != "stay_north"} == before


def test_the_tests_load_only_their_own_plugin_whatever_else_is_installed(
    plugin_path, tmp_path_factory
):
    """Another plugin package on the path (as a user's would be) changes nothing the tests load
    from their own folder; loading from everywhere does see it (the isolation is real)."""
    other = tmp_path_factory.mktemp("installed")
    (other / "lazy_plugin.py").write_text(PLUGIN.replace("stay_north", "lazy_rw"))
    info = other / "lazy_plugin-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: lazy-plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[mfis_suite.methods]\nlazy_rw = lazy_plugin:Stay\n")
    sys.path.insert(0, str(other))
    try:
        _install(plugin_path, "stay_north = north_plugin:Stay")
        assert load_plugins(path=[str(plugin_path)]) == ["stay_north"]
        METHODS.pop("stay_north", None)
        assert "lazy_rw" in load_plugins()  # without the isolation the other one is loaded too
    finally:
        sys.path.remove(str(other))
        METHODS.pop("lazy_rw", None)
        sys.modules.pop("lazy_plugin", None)
