"""The committed record (``results/NAME/`` and ``reports/NAME.*`` of the studies ``all`` runs):
one code version, paper scale, under 60 MiB, and the README's tables are the ones it gives."""

import importlib.util
import json
from pathlib import Path

import pandas as pd
import pytest

from suite.study.spec import load_spec, record_studies

ROOT = Path(__file__).resolve().parents[1]
RESULTS, REPORTS = ROOT / "results", ROOT / "reports"
LIMIT = 60 * 2**20


def _tool():
    spec = importlib.util.spec_from_file_location(
        "record_table", ROOT / "tools" / "record_table.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _finished():
    return [n for n in record_studies() if (RESULTS / n / "claims.json").is_file()]


def test_the_readme_holds_the_tables_the_record_gives():
    tool = _tool()
    readme = (ROOT / "README.md").read_text()
    for start, end, text in [
        (tool.START, tool.END, tool.tables(RESULTS)),
        (tool.WORLD_START, tool.WORLD_END, tool.world_table(RESULTS)),
    ]:
        held = readme.split(start, 1)[1].split(end, 1)[0].strip()
        assert held == text.strip(), "run: python tools/record_table.py --write"


def test_the_record_is_paper_scale_made_by_one_code_version_and_small():
    finished = _finished()
    if not finished:
        pytest.skip("no finished study in the record yet")
    prints = set()
    for name in finished:
        meta = json.loads((RESULTS / name / "meta.json").read_text())
        assert meta["scale"] == "paper" and meta["seeds"] >= 5 and not meta["warnings"]
        assert meta["git_dirty"] is False and not meta["stale_cells_reused"]
        assert meta["cells"] == len(list((RESULTS / name / "cells").glob("*.json")))
        prints.add(meta["code_fingerprint"])
        rows = pd.read_csv(RESULTS / name / "rows.csv.gz")
        assert len(rows) and rows["cell"].nunique() == meta["cells"]
        spec = load_spec(name)
        assert {f"{name}.png", f"{name}.pdf"} <= {p.name for p in (RESULTS / name).iterdir()}
        assert (REPORTS / f"{name}.ipynb").is_file() and (REPORTS / f"{name}.html").is_file()
        assert spec.deviations, f"{name}: the spec states no deviation from the paper"
    # every stored cell, finished study or not, was made by the same code
    for name in record_studies():
        for marker in (
            (RESULTS / name / "cells").glob("*.json") if (RESULTS / name).is_dir() else []
        ):
            prints.add(json.loads(marker.read_text())["code"])
    assert len(prints) == 1, f"the record mixes code versions: {sorted(prints)}"
    size = sum(
        p.stat().st_size
        for name in record_studies()
        for p in [*(RESULTS / name).rglob("*"), *REPORTS.glob(f"{name}.*")]
        if p.is_file() and "quick" not in p.relative_to(ROOT).parts
    )
    assert size < LIMIT, f"the record is {size / 2**20:.1f} MiB, over 60 MiB"


def test_every_committed_cell_verifies_and_belongs_to_its_study():
    """Each stored cell of the record passes the store's own check (checksum of the compressed
    rows, count, key, configuration) against the study's [paper] sweep. A record made by older
    code than this checkout's still verifies (its cells are kept, not reused by a run); the
    README says which code made it (``provenance``), and the test above that it is one version."""
    from suite.study.spec import cell_key, expand
    from suite.study.store import CellStore

    for name in record_studies():
        folder = RESULTS / name / "cells"
        if not folder.is_dir():
            continue
        cells = expand(load_spec(name), quick=False)
        keys = [cell_key(c) for c in cells]
        stored = {p.name.removesuffix(".json") for p in folder.glob("*.json")}
        assert stored <= set(keys), f"{name}: cells of another sweep are stored"
        assert not list(folder.glob("*.csv")), f"{name}: uncompressed cells"
        store = CellStore(folder, create=False, reuse_stale=True)
        assert store.finished(cells, keys) == len(stored), f"{name}: {store.redone}"
