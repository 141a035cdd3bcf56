"""``tools/rekey_record.py`` re-keys stale cells only after rerunning a sample of them with today's
code and finding the same rows; on copies of committed cells, both ways."""

import importlib.util
import json
import shutil
from pathlib import Path

import pytest

from suite.study.store import CellStore

ROOT = Path(__file__).resolve().parents[1]
STUDY = "distribution"

pytestmark = pytest.mark.slow  # reruns committed cells


def _tool():
    spec = importlib.util.spec_from_file_location(
        "rekey_record", ROOT / "tools" / "rekey_record.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture
def stale(tmp_path):
    """Two committed heuristic cells of one study, copied, their fingerprints made stale."""
    folder = ROOT / "results" / STUDY / "cells"
    picked = [
        m
        for m in sorted(folder.glob("*.json"))
        if json.loads(m.read_text())["cell"]["method"] in ("rw", "sspg")
    ][:2]
    if len(picked) < 2:
        pytest.skip(f"the committed {STUDY} study has no heuristic cells")
    cells = tmp_path / "results" / STUDY / "cells"
    cells.mkdir(parents=True)
    for marker in picked:
        record = json.loads(marker.read_text())
        (cells / marker.name).write_text(json.dumps({**record, "code": "0123456789abcdef"}))
        rows = marker.name.removesuffix(".json") + ".csv.gz"
        shutil.copy(folder / rows, cells / rows)
    return tmp_path / "results"


def test_stale_cells_are_rerun_compared_and_rekeyed(stale):
    tool = _tool()
    store = CellStore(stale / STUDY / "cells", create=False)
    assert all(why and why.startswith("made by other code") for why in store.audit().values())
    verified = tool.verify(stale, [STUDY])
    assert len(verified[STUDY]) >= 1
    assert tool.apply(stale, verified) == 2
    assert all(why is None for why in store.audit().values())
    assert tool.verify(stale, [STUDY]) == {STUDY: []}  # nothing stale is left


def test_a_difference_stops_the_rekey_and_changes_nothing(stale, monkeypatch):
    tool = _tool()
    real = tool.run_cell

    def altered(cell):
        key, rows, wall = real(cell)
        rows["objective"] = rows["objective"] + 1e-9
        return key, rows, wall

    monkeypatch.setattr(tool, "run_cell", altered)
    before = {p.name: p.read_bytes() for p in (stale / STUDY / "cells").iterdir()}
    with pytest.raises(SystemExit, match="objective"):
        tool.verify(stale, [STUDY])
    assert {p.name: p.read_bytes() for p in (stale / STUDY / "cells").iterdir()} == before


def test_a_rounding_in_the_last_bits_is_the_same_row_and_a_change_is_not():
    """Floats agree to ``FLOAT_TOLERANCE``: the same code on another CPU (a record made on one
    machine, rerun on another) can round a reduction's last bits differently."""
    import pandas as pd

    tool = _tool()
    stored = pd.DataFrame({"method": ["sspg", "rw"], "objective": [136.71773810970308, 0.0]})
    rounded = stored.assign(objective=[136.71773810970305, 1e-17])
    assert tool.compare(stored, rounded) == []
    changed = stored.assign(objective=stored["objective"] + 1e-9)
    assert tool.compare(stored, changed) and "objective: row 0" in tool.compare(stored, changed)[0]
    assert tool.compare(stored, stored.assign(method=["sspg", "sspg"]))  # text exactly
    assert tool.compare(stored, stored.assign(objective=[136.7, float("nan")]))


def test_a_verification_is_used_only_by_the_code_that_made_it_and_only_if_it_covers_all(
    stale, tmp_path
):
    tool = _tool()
    verified = tool.verify(stale, [STUDY])
    good = tmp_path / "verified.json"
    good.write_text(json.dumps({"studies": verified, "fingerprints": tool._prints()}))
    assert tool.load_verified(good, stale) == verified
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"studies": verified, "fingerprints": {"rw": "0" * 16}}))
    with pytest.raises(SystemExit, match="made by other code"):
        tool.load_verified(other, stale)
    partial = tmp_path / "partial.json"
    partial.write_text(json.dumps({"studies": {STUDY: []}, "fingerprints": tool._prints()}))
    with pytest.raises(SystemExit, match="not verified"):
        tool.load_verified(partial, stale)
