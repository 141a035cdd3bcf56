"""``python -m suite.record estimates`` sets a study's stored cells' real time beside the dry run's
estimate, by method, input and team size; on a synthetic cell store with known times."""

import json
from pathlib import Path

import pytest

from suite.study.dryrun import cell_cost, load_rates
from suite.study.spec import expand, load_spec

ROOT = Path(__file__).resolve().parents[1]


def _tool():
    from suite.record import estimates

    return estimates


def _store(results: Path, cells, seconds, written=True):
    folder = results / "comparison" / "cells"
    folder.mkdir(parents=True, exist_ok=True)
    for i, (cell, wall) in enumerate(zip(cells, seconds, strict=True)):
        (folder / f"{i:016x}.json").write_text(json.dumps({"cell": cell, "wall_seconds": wall}))
        if written:
            (folder / f"{i:016x}.csv.gz").write_bytes(b"")


def test_real_and_estimated_seconds_per_method_and_team(tmp_path, capsys):
    cells = [c for c in expand(load_spec("comparison"), quick=True) if c["method"] == "sspg"]
    robots = sorted({c["world"]["n_robots"] for c in cells})
    assert len(robots) >= 2
    seconds = [10.0 * c["world"]["n_robots"] for c in cells]
    _store(tmp_path, cells, seconds)
    frame = _tool().table("comparison", tmp_path)
    rates = load_rates(tmp_path)
    assert frame["method"].tolist() == ["sspg"] * len(robots)
    assert frame["n_robots"].tolist() == robots
    for row in frame.itertuples():
        mine = [c for c in cells if c["world"]["n_robots"] == row.n_robots]
        assert row.cells == len(mine) and row.real_s == pytest.approx(10.0 * row.n_robots)
        estimate = sum(cell_cost(c, rates).seconds for c in mine) / len(mine)
        assert row.estimate_s == pytest.approx(estimate)
        assert row.real_over_estimate == pytest.approx(row.real_s / estimate)
    from suite.record.__main__ import main

    assert main(["--results", str(tmp_path), "estimates", "comparison"]) == 0
    total = sum(seconds) / 3600
    assert f"{len(cells)} cells: {total:.2f} h of cell time" in capsys.readouterr().out


def test_a_cell_being_written_is_left_out_and_bad_input_is_named(tmp_path):
    tool = _tool()
    with pytest.raises(ValueError, match="no cell store"):
        tool.table("comparison", tmp_path)
    cells = expand(load_spec("comparison"), quick=True)[:2]
    _store(tmp_path, cells, [1.0, 2.0], written=False)  # markers without their rows
    with pytest.raises(ValueError, match="no finished cell"):
        tool.table("comparison", tmp_path)
    (tmp_path / "comparison" / "cells" / f"{0:016x}.csv.gz").write_bytes(b"")
    assert tool.table("comparison", tmp_path)["cells"].sum() == 1
    with pytest.raises(ValueError, match="'colour' is not a field"):
        tool.table("comparison", tmp_path, by="colour")
