"""The committed record (``results/NAME/`` and ``reports/NAME.*`` of the studies ``all`` runs):
one code version, paper scale, under 60 MiB, and the README's tables are the ones it gives.

A remake of the record that spans several sessions is committed as it goes under ``remake/``
(``remake/results``, ``remake/reports``) and moved over the record when every study is finished;
the same checks hold there, so a damaged, mixed or foreign cell cannot be committed unnoticed."""

import importlib.util
import json
from pathlib import Path

import pandas as pd
import pytest

from suite.study.spec import load_spec, record_studies

ROOT = Path(__file__).resolve().parents[1]
RESULTS, REPORTS = ROOT / "results", ROOT / "reports"
#: the record, and the remake in progress where one is committed
RECORDS = [
    pytest.param(RESULTS, REPORTS, id="record"),
    pytest.param(ROOT / "remake" / "results", ROOT / "remake" / "reports", id="remake"),
]
LIMIT = 60 * 2**20


def _tool():
    spec = importlib.util.spec_from_file_location(
        "record_table", ROOT / "tools" / "record_table.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _finished(results):
    return [n for n in record_studies() if (results / n / "claims.json").is_file()]


def test_the_readme_holds_the_tables_the_record_gives():
    tool = _tool()
    readme = (ROOT / "README.md").read_text()
    for start, end, text in [
        (tool.START, tool.END, tool.tables(RESULTS)),
        (tool.WORLD_START, tool.WORLD_END, tool.world_table(RESULTS)),
    ]:
        held = readme.split(start, 1)[1].split(end, 1)[0].strip()
        assert held == text.strip(), "run: python tools/record_table.py --write"


def _check_record(results, reports, remake):
    """Assert what a committed record (or remake in progress) must be; return its fingerprints."""
    prints = set()
    for name in _finished(results):
        meta = json.loads((results / name / "meta.json").read_text())
        assert meta["scale"] == "paper" and meta["seeds"] >= 5 and not meta["warnings"]
        assert meta["git_dirty"] is False and not meta["stale_cells_reused"]
        assert meta["cells"] == len(list((results / name / "cells").glob("*.json")))
        prints.add(meta["code_fingerprint"])
        rows = pd.read_csv(results / name / "rows.csv.gz")
        assert len(rows) and rows["cell"].nunique() == meta["cells"]
        spec = load_spec(name)
        assert {f"{name}.png", f"{name}.pdf"} <= {p.name for p in (results / name).iterdir()}
        assert (reports / f"{name}.ipynb").is_file() and (reports / f"{name}.html").is_file()
        assert spec.deviations, f"{name}: the spec states no deviation from the paper"
    # every stored cell, finished study or not, was made by the same code
    for name in record_studies():
        for marker in (
            (results / name / "cells").glob("*.json") if (results / name).is_dir() else []
        ):
            prints.add(json.loads(marker.read_text())["code"])
    assert len(prints) <= 1, f"the record mixes code versions: {sorted(prints)}"
    if remake and prints:  # a remake in progress goes on with this code, or starts again
        from suite.study.store import code_fingerprint

        assert prints == {code_fingerprint()}, (
            f"the remake was made by {sorted(prints)}, this checkout's suite/ is "
            f"{code_fingerprint()}: the remake must start again (delete it) or suite/ go back"
        )
    size = sum(
        p.stat().st_size
        for name in record_studies()
        for p in [*(results / name).rglob("*"), *reports.glob(f"{name}.*")]
        if p.is_file() and "quick" not in p.relative_to(results.parent).parts
    )
    assert size < LIMIT, f"the record is {size / 2**20:.1f} MiB, over 60 MiB"
    return prints


def _check_cells(results):
    """Each stored cell passes the store's own check (checksum of the compressed rows, count,
    key, configuration) against its study's [paper] sweep."""
    from suite.study.spec import cell_key, expand
    from suite.study.store import CellStore

    for name in record_studies():
        folder = results / name / "cells"
        if not folder.is_dir():
            continue
        cells = expand(load_spec(name), quick=False)
        keys = [cell_key(c) for c in cells]
        stored = {p.name.removesuffix(".json") for p in folder.glob("*.json")}
        assert stored <= set(keys), f"{name}: cells of another sweep are stored"
        assert not list(folder.glob("*.csv")), f"{name}: uncompressed cells"
        store = CellStore(folder, create=False, reuse_stale=True)
        why = {k: store.check(k, c) for c, k in zip(cells, keys) if k in stored}
        bad = {k: w for k, w in why.items() if not store.usable(w)}
        assert not bad, f"{name}: {bad}"


@pytest.mark.parametrize("results, reports", RECORDS)
def test_the_record_is_paper_scale_made_by_one_code_version_and_small(results, reports):
    if not results.is_dir():
        pytest.skip(f"no {results.relative_to(ROOT)}")
    if not _check_record(results, reports, remake=results != RESULTS):
        pytest.skip(f"no cell in {results.relative_to(ROOT)} yet")


@pytest.mark.parametrize("results", [p.values[0] for p in RECORDS], ids=["record", "remake"])
def test_every_committed_cell_verifies_and_belongs_to_its_study(results):
    """A record made by older code than this checkout's still verifies (its cells are kept, not
    reused by a run); the README says which code made it (``provenance``), and the test above
    that it is one version."""
    _check_cells(results)


def _copy_cells(tmp_path, count):
    """The first ``count`` cells of the committed record's first stored study, copied to a
    results folder of their own; their names."""
    import shutil

    for name in record_studies():
        folder = RESULTS / name / "cells"
        markers = sorted(folder.glob("*.json"))[:count] if folder.is_dir() else []
        if len(markers) == count:
            break
    else:
        pytest.skip("no study of the committed record stores enough cells")
    cells = tmp_path / "results" / name / "cells"
    cells.mkdir(parents=True)
    for marker in markers:
        shutil.copy(marker, cells / marker.name)
        rows = marker.with_name(marker.name.removesuffix(".json") + ".csv.gz")
        shutil.copy(rows, cells / rows.name)
    return cells, markers


def test_the_record_checks_fail_on_mixed_stale_foreign_or_damaged_cells(tmp_path):
    """The checks above, on copies of committed cells where the answer is known, both ways."""
    from suite.study.store import code_fingerprint

    cells, markers = _copy_cells(tmp_path, 2)
    results, reports = tmp_path / "results", tmp_path / "reports"
    made_by = json.loads(markers[0].read_text())["code"]
    assert _check_record(results, reports, remake=False) == {made_by}
    _check_cells(results)
    # a remake goes on only with the code that began it
    if made_by != code_fingerprint():
        with pytest.raises(AssertionError, match="the remake must start again"):
            _check_record(results, reports, remake=True)
    # two code versions
    second = cells / markers[1].name
    record = json.loads(second.read_text())
    second.write_text(json.dumps({**record, "code": "0123456789abcdef"}))
    with pytest.raises(AssertionError, match="mixes code versions"):
        _check_record(results, reports, remake=False)
    second.write_text(json.dumps(record))
    # damaged rows
    rows = cells / (markers[1].name.removesuffix(".json") + ".csv.gz")
    rows.write_bytes(rows.read_bytes()[:-8])
    with pytest.raises(AssertionError, match="checksum"):
        _check_cells(results)
    rows.unlink()
    second.unlink()
    # a cell no sweep of the study holds
    foreign = cells / "ffffffffffffffff.json"
    foreign.write_text(markers[0].read_text())
    with pytest.raises(AssertionError, match="cells of another sweep"):
        _check_cells(results)


def test_the_table_shows_a_beyond_the_paper_study_by_its_summary_claims(tmp_path):
    """A study of a paper figure shows every claim; one beyond the paper (no figure) only the
    claims that sum up its settings, with how many were confirmed, refuted and inconclusive."""
    tool = _tool()
    setting = {
        "claim": "[beyond the paper] Rollout outperforms SSPG (ℓ = 1, 10×10)",
        "statistic": "difference",
        "value": 4.05,
        "threshold": 0.0,
        "verdict": "confirmed",
        "detail": {"ci_low": 0.4, "ci_high": 7.69},
    }
    summary = {
        "claim": "[beyond the paper] Rollout outperforms SSPG in every setting",
        "statistic": "settings where the difference's interval lies above 0",
        "value": 1,
        "threshold": 3,
        "verdict": "inconclusive",
        "detail": {"refuted_settings": 0, "inconclusive_settings": 2},
    }
    meta = {"workers": 2, "wall_seconds_this_run": 90.0, "cells_run_now": 18, "cells": 18}
    meta |= {"code_fingerprint": "0123456789abcdef", "git_commit": "abcdef0123"}
    for name, claims in (("sensitivity", [setting, summary]), ("distribution", [setting])):
        (tmp_path / name).mkdir()
        (tmp_path / name / "claims.json").write_text(json.dumps(claims))
        (tmp_path / name / "meta.json").write_text(json.dumps(meta))
    text = tool.tables(tmp_path)
    assert "| beyond the paper `sensitivity` |" in text
    assert "1 of 3 settings confirmed, 0 refuted, 2 inconclusive" in text
    assert text.count("Rollout outperforms SSPG (ℓ = 1, 10×10)") == 1  # the paper study's
    assert "4.05 [0.4, 7.69]" in text
    assert "| Fig. 6 `distribution` | 1 min 30 s (2 workers) | 18 |" in text
    assert "| Fig. 2 `uncertainty` | not finished: 0 cells stored |" in text
