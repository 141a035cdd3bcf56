"""The committed record (``results/NAME/`` and ``reports/NAME.*`` of the studies ``all`` runs):
paper scale, every stored cell verified against today's code by its fingerprint, under ``LIMIT``,
and ``docs/RECORD.md`` and the README's headline are the pages the record tool makes of it.

A remake of the record that spans several sessions is committed as it goes under ``remake/``
(``remake/results``, ``remake/reports``) and moved over the record when every study is finished;
the same checks hold there, so a damaged, stale or foreign cell cannot be committed unnoticed."""

import importlib.util
import json
import shutil
import subprocess
from pathlib import Path

import pytest

from suite.study.spec import load_spec, record_studies
from suite.study.table import load_rows

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
RESULTS, REPORTS = ROOT / "results", ROOT / "reports"
#: the record, and the remake in progress where one is committed
RECORDS = [
    pytest.param(RESULTS, REPORTS, id="record"),
    pytest.param(ROOT / "remake" / "results", ROOT / "remake" / "reports", id="remake"),
]
#: the record's size limit (rows and cells are stored compressed); raise it only with a reason
#: in the CHANGELOG (raised to 112 MiB by issue 32, where it says why)
LIMIT = 112 * 2**20


def _tool():
    spec = importlib.util.spec_from_file_location(
        "record_table", ROOT / "tools" / "record_table.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _pending(results):
    """The results folder's remake declaration (``tools/record_table.py``'s ``PENDING``)."""
    return _tool().pending(results)


def _made_by_its_meta(results, name):
    """Every stored cell of a study carries the fingerprint its meta.json names for its method:
    the study was made by one code version."""
    meta = json.loads((results / name / "meta.json").read_text())
    prints = meta["code_fingerprints"]
    for marker in (results / name / "cells").glob("*.json"):
        record = json.loads(marker.read_text())
        method = record["cell"].get("method")
        assert record.get("code") == prints.get(method), (
            f"{name}: cell {marker.name} was made by code {record.get('code')}, its meta.json "
            f"names {prints.get(method)} for {method!r}"
        )


def _finished(results):
    return [n for n in record_studies() if (results / n / "claims.json").is_file()]


def test_the_record_pages_hold_what_the_record_gives():
    tool = _tool()
    assert (ROOT / "docs" / "RECORD.md").read_text() == tool.record_page(RESULTS), (
        "run: python tools/record_table.py --write"
    )
    held = tool.held_headline((ROOT / "README.md").read_text())
    assert held == tool.headline(RESULTS).strip(), "run: python tools/record_table.py --write"


def _check_record(results, reports):
    """Assert what a committed record (or remake in progress) must be; return how many cells
    it stores."""
    from suite.study.fingerprint import study_fingerprints
    from suite.study.spec import expand

    for name in _finished(results):
        meta = json.loads((results / name / "meta.json").read_text())
        assert meta["scale"] == "paper" and meta["seeds"] >= 5 and not meta["warnings"]
        assert meta["git_dirty"] is False and not meta["stale_cells_reused"]
        assert meta["cells"] == len(list((results / name / "cells").glob("*.json")))
        if _pending(results):  # a declared remake: the code that made the cells, one version
            _made_by_its_meta(results, name)
        else:
            today = study_fingerprints(expand(load_spec(name), quick=False))
            assert meta["code_fingerprint"] == today["code_fingerprint"], (
                f"{name}: its meta.json names code {meta['code_fingerprint']}, today's code "
                f"gives its cells {today['code_fingerprint']}"
            )
        rows = load_rows(results / name)
        assert len(rows) and rows["cell"].nunique() == meta["cells"]
        spec = load_spec(name)
        # a study's figures are named by its check (`beyond`'s is versus_sspg.png)
        drawn = {p.name for p in (results / name).iterdir()}
        assert {f"{spec.check}.png", f"{spec.check}.pdf"} <= drawn, f"{name}: no figure in {drawn}"
        assert (reports / f"{name}.ipynb").is_file() and (reports / f"{name}.html").is_file()
        assert spec.deviations, f"{name}: the spec states no deviation from the paper"
    size = sum(
        p.stat().st_size
        for name in record_studies()
        for p in [*(results / name).rglob("*"), *reports.glob(f"{name}.*")]
        if p.is_file() and "quick" not in p.relative_to(results.parent).parts
    )
    assert size < LIMIT, f"the record is {size / 2**20:.1f} MiB, over {LIMIT / 2**20:.0f} MiB"
    return sum(len(list((results / n / "cells").glob("*.json"))) for n in _finished(results))


def _check_cells(results):
    """Each stored cell belongs to its study's [paper] sweep and passes the store's own check
    against today's code: checksum of the compressed rows, count, key, configuration and the
    fingerprint of the code its rows depend on."""
    from suite.study.keys import cell_key
    from suite.study.spec import expand
    from suite.study.store import STALE, CellStore

    declared = _pending(results)
    for name in record_studies():
        folder = results / name / "cells"
        if not folder.is_dir():
            continue
        stored = {p.name.removesuffix(".json") for p in folder.glob("*.json")}
        if not declared:  # a declared remake: today's spec may sweep other cells (new options)
            keys = {cell_key(c) for c in expand(load_spec(name), quick=False)}
            assert stored <= keys, f"{name}: cells of another sweep are stored"
        assert not list(folder.glob("*.csv")), f"{name}: uncompressed cells"
        bad = {k: w for k, w in CellStore(folder, create=False).audit().items() if w is not None}
        if declared and (results / name / "meta.json").is_file():
            # a declared remake: cells made by the code their meta names are not today's
            _made_by_its_meta(results, name)
            bad = {k: w for k, w in bad.items() if not w.startswith(STALE)}
        assert not bad, f"{name}: {len(bad)} stored cells do not verify: {bad}"


def _missing(results):
    """The studies of the record with no finished results in ``results``: the record checks
    look at the finished ones, so a study missing from a commit would otherwise pass unseen."""
    return [n for n in record_studies() if n not in _finished(results)]


def _ignored(root, names):
    """The files of the record's studies (``results/NAME/``, ``reports/NAME.*``) that
    ``root``'s .gitignore keeps out of a commit."""
    paths = [p for n in names for p in (f"results/{n}/claims.json", f"reports/{n}.html")]
    done = subprocess.run(
        ["git", "check-ignore", "--no-index", *paths], cwd=root, capture_output=True, text=True
    )
    assert done.returncode in (0, 1), done.stderr  # 0: some are ignored, 1: none
    return done.stdout.split()


def test_every_study_of_the_record_is_in_it_and_none_is_kept_out_of_a_commit():
    if not _pending(RESULTS):
        assert not _missing(RESULTS), f"studies of the record not in results/: {_missing(RESULTS)}"
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    ignored = _ignored(ROOT, record_studies())
    assert not ignored, f".gitignore keeps {ignored} out of the record (add !results/NAME/)"


def test_a_missing_or_ignored_study_is_found(tmp_path):
    """Both checks above, on a copy: one study's results gone, one study's folder ignored."""
    names = record_studies()
    results = tmp_path / "results"
    for name in names[1:]:
        (results / name).mkdir(parents=True)
        (results / name / "claims.json").write_text("[]")
    assert _missing(results) == names[:1]
    if shutil.which("git") is None:
        pytest.skip("no git")
    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)
    kept = "".join(f"!results/{n}/\n" for n in names[1:])
    (tmp_path / ".gitignore").write_text(f"results/*/\n{kept}")
    assert _ignored(tmp_path, names) == [f"results/{names[0]}/claims.json"]
    (tmp_path / ".gitignore").write_text(f"results/*/\n{kept}!results/{names[0]}/\n")
    assert _ignored(tmp_path, names) == []


@pytest.mark.parametrize("results, reports", RECORDS)
def test_the_record_is_paper_scale_and_small(results, reports):
    if not results.is_dir():
        pytest.skip(f"no {results.relative_to(ROOT)}")
    if not _check_record(results, reports):
        pytest.skip(f"no finished study in {results.relative_to(ROOT)} yet")


@pytest.mark.parametrize("results", [p.values[0] for p in RECORDS], ids=["record", "remake"])
def test_every_committed_cell_verifies_against_todays_code_and_belongs_to_its_study(results):
    if not results.is_dir():
        pytest.skip(f"no {results.relative_to(ROOT)}")
    _check_cells(results)


@pytest.mark.parametrize("results", [p.values[0] for p in RECORDS], ids=["record", "remake"])
def test_a_declared_remake_is_one_that_is_due(results):
    """``remake_pending.json`` is there exactly while some stored cell is not today's: a
    declaration with nothing stale, or stale cells with none, fails."""
    if not results.is_dir():
        pytest.skip(f"no {results.relative_to(ROOT)}")
    stale = sum(w is not None for cells in _tool().audit(results).values() for w in cells.values())
    declared = _pending(results)
    if declared:
        assert stale, "remake_pending.json declares a remake, but every cell is today's"
        assert {"why", "until", "by"} <= set(declared)
    else:
        assert not stale, f"{stale} stored cells are not today's and no remake is declared"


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
    if _pending(RESULTS):  # the record awaits its remake: its checks, on the copies
        shutil.copy(RESULTS / "remake_pending.json", tmp_path / "results" / "remake_pending.json")
        shutil.copy(RESULTS / name / "meta.json", tmp_path / "results" / name / "meta.json")
    for marker in markers:
        shutil.copy(marker, cells / marker.name)
        rows = marker.with_name(marker.name.removesuffix(".json") + ".csv.gz")
        shutil.copy(rows, cells / rows.name)
    return cells, markers


def test_the_record_checks_fail_on_stale_foreign_or_damaged_cells(tmp_path):
    """The checks above, on copies of committed cells where the answer is known, both ways."""
    cells, markers = _copy_cells(tmp_path, 2)
    results = tmp_path / "results"
    _check_cells(results)
    # a cell whose code fingerprint is not the one today's code gives it
    second = cells / markers[1].name
    record = json.loads(second.read_text())
    second.write_text(json.dumps({**record, "code": "0123456789abcdef"}))
    made_by = "was made by code 0123456789abcdef, its meta.json names"
    stale = made_by if _pending(results) else "do not verify.*made by other code"
    with pytest.raises(AssertionError, match=stale):
        _check_cells(results)
    second.write_text(json.dumps(record))
    _check_cells(results)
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
    alien = "do not verify.*ffffffffffffffff" if _pending(results) else "cells of another sweep"
    with pytest.raises(AssertionError, match=alien):
        _check_cells(results)


def test_a_meta_naming_other_code_fails_the_record_check(tmp_path):
    import shutil

    name = _finished(RESULTS)[0] if _finished(RESULTS) else pytest.skip("no finished study")
    results, reports = tmp_path / "results", tmp_path / "reports"
    shutil.copytree(RESULTS / name, results / name)
    reports.mkdir()
    for suffix in (".ipynb", ".html"):
        shutil.copy(REPORTS / f"{name}{suffix}", reports / f"{name}{suffix}")
    if _pending(RESULTS):
        shutil.copy(RESULTS / "remake_pending.json", results / "remake_pending.json")
    assert _check_record(results, reports)
    meta = results / name / "meta.json"
    data = json.loads(meta.read_text())
    if _pending(results):  # checked against the code that made the cells: its meta's prints
        prints = {m: "x" * 16 for m in data["code_fingerprints"]}
        meta.write_text(json.dumps({**data, "code_fingerprints": prints}))
        with pytest.raises(AssertionError, match="its meta.json names xxxxxxxxxxxxxxxx"):
            _check_record(results, reports)
        return
    meta.write_text(json.dumps({**data, "code_fingerprint": "x" * 16}))
    with pytest.raises(AssertionError, match="today's code gives its cells"):
        _check_record(results, reports)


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


def test_the_headline_shows_each_studys_named_claims_with_its_protocol(tmp_path):
    tool = _tool()
    spec = load_spec("distribution")
    claims = [
        {
            "claim": text,
            "statistic": "s",
            "value": 1.5,
            "threshold": 1.0,
            "verdict": "refuted",
            "detail": {"ci_low": 1.2, "ci_high": 1.8},
        }
        for text in spec.headline
    ]
    (tmp_path / "distribution").mkdir()
    (tmp_path / "distribution" / "claims.json").write_text(json.dumps(claims))
    text = tool.headline(tmp_path)
    assert (
        f"| Fig. 6 `distribution` | {tool.protocol(spec)} | {spec.headline[0]} | 1.5 [1.2, 1.8] | ✗ refuted |"
        in text
    )
    assert tool.protocol(spec) == (
        "random starts; learners act greedily with their trained policy (no best-of-N); "
        "5 seeds × 20 episodes"
    )
    assert "| Fig. 2 `uncertainty` |" in text and "*(not finished)*" in text
    # claims made before records named their protocol: the spec's, with the record's seeds
    (tmp_path / "distribution" / "meta.json").write_text(json.dumps({"seeds": 3}))
    assert "; 3 seeds × 20 episodes |" in tool.headline(tmp_path)
    (tmp_path / "distribution" / "claims.json").write_text(json.dumps(claims[1:]))
    with pytest.raises(SystemExit, match="headline claim"):
        tool.headline(tmp_path)


def test_a_claim_with_its_own_protocol_shows_it_in_the_headline_and_the_record(tmp_path):
    """The protocol study's claims differ in protocol (best-of-N against SSPG's mean or best,
    the greedy policy): each row names its own where it differs from the row above's."""
    tool = _tool()
    spec = load_spec("protocol")
    protocols = ["the paper's: best of N vs mean", "the paper's: best of N vs best of N"]
    protocols += [protocols[1], "the greedy policy, no best-of-N"]
    claims = [
        {
            "claim": text,
            "statistic": "s",
            "value": 2.0,
            "threshold": 0.0,
            "verdict": "confirmed",
            "detail": {"ci_low": 1.0, "ci_high": 3.0},
            "protocol": protocol,
        }
        for text, protocol in zip(spec.headline, protocols)
    ]
    (tmp_path / "protocol").mkdir()
    (tmp_path / "protocol" / "claims.json").write_text(json.dumps(claims))
    (tmp_path / "protocol" / "meta.json").write_text(
        json.dumps({"workers": 2, "wall_seconds_this_run": 60.0, "cells_run_now": 4, "cells": 4})
    )
    for text in (tool.headline(tmp_path), tool.tables(tmp_path)):
        rows = [line for line in text.splitlines() if "`protocol`" in line or "| Fig. 5 |" in line]
        rows += [line for line in text.splitlines() if any(c["claim"] in line for c in claims)]
        shown = [p for p in dict.fromkeys(protocols) if any(f"| {p} |" in r for r in rows)]
        assert shown == list(dict.fromkeys(protocols))  # each protocol once, where it changes
        second = next(r for r in text.splitlines() if spec.headline[2] in r)
        assert f"| {protocols[2]} |" not in second  # the same as the row above's: left blank
