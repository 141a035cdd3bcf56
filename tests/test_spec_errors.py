"""Spec errors name their file and table (issue 51, item 2); a spec without ``[world]`` says which
world it runs on; an empty file says it is empty; a missing kind lists every kind."""

from __future__ import annotations

import pytest

from suite.study.kinds import KINDS
from suite.study.spec import expand, load_spec, world_line

HEAD = 'kind = "evaluate"\ncheck = "comparison"\nfigure = "x"\nclaim = "x"\n'
QUICK = '[quick]\nseeds = 1\nepisodes = 1\nrobots = [2]\nmethods = ["rw"]\n'


def _spec(tmp_path, text: str, name: str = "mine"):
    (tmp_path / f"{name}.toml").write_text(text)
    return lambda: load_spec(name, tmp_path)


@pytest.mark.parametrize(
    ("world", "message"),
    [
        ("n_robots = -2", "mine.toml: [world] n_robots must be an integer"),
        ("height = 0", "mine.toml: [world] height must be an integer ≥ 1, got 0"),
        ("budget_pct = 200.0", "mine.toml: [world] budget_pct must be a finite number"),
    ],
)
def test_a_world_error_names_the_file_and_the_table(tmp_path, world, message):
    with pytest.raises(ValueError) as err:
        _spec(tmp_path, f"{HEAD}[world]\n{world}\n{QUICK}")()
    assert str(err.value).startswith(message)


def test_an_expanded_world_error_names_the_scale_and_the_world(tmp_path):
    spec = _spec(
        tmp_path,
        f"{HEAD}[world]\nheight = 2\nwidth = 2\nn_robots = 1\n{QUICK.replace('[2]', '[5]')}",
    )()
    with pytest.raises(ValueError, match=r"^mine\.toml: \[quick\] with \[world\]: n_robots"):
        expand(spec, quick=True)


def test_an_empty_file_and_a_missing_kind_say_so(tmp_path):
    with pytest.raises(ValueError, match="mine.toml: the file is empty; a spec gives kind"):
        _spec(tmp_path, "\n  \n")()
    with pytest.raises(ValueError) as err:
        _spec(tmp_path, QUICK)()
    assert all(kind in str(err.value) for kind in KINDS) and "got None" in str(err.value)


def test_a_spec_without_a_world_table_names_the_default_world(tmp_path):
    spec = _spec(tmp_path, HEAD + QUICK)()
    line = world_line(spec, quick=True)
    assert "world: 19×19 grid, robots [2]" in line and "[world] gives none" in line
    given = _spec(tmp_path, f"{HEAD}[world]\nheight = 6\nwidth = 6\n{QUICK}", "six")()
    assert "world: 6×6 grid" in world_line(given, True) and "gives height 6, width 6" in (
        world_line(given, True)
    )
