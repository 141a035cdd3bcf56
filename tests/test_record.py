"""The committed record (``results/NAME/`` and ``reports/NAME.*`` of the studies of the record's
policy, ``suite/record/policy.toml``): paper scale, each row stored once, every stored cell
verified against today's sweep and code by its key, settings, checksum and fingerprint, without
rerunning a cell, under the policy's size limit; and ``docs/RECORD.md``, the README's headline and
``.gitignore``'s allow-list are the pages ``python -m suite.record pages`` makes of it.

These run in the fast lane (``make test``): a contributor learns at once that a change stales
cells, and which. A remake of the record that spans several sessions is committed as it goes
under ``remake/`` and promoted over the record (``python -m suite.record promote``) when every
study is finished; the same checks hold there."""

import functools
import json
import shutil
import subprocess
from pathlib import Path

import pytest

from suite.record import pages
from suite.record.audit import audit_study, kind_of, summary
from suite.study.policy import policy
from suite.study.spec import load_spec, record_studies
from suite.study.store import MANIFEST
from suite.study.table import TABLE

ROOT = Path(__file__).resolve().parents[1]
RESULTS, REPORTS = ROOT / "results", ROOT / "reports"
#: the record, and the remake in progress where one is committed
RECORDS = [
    pytest.param(RESULTS, REPORTS, id="record"),
    pytest.param(ROOT / "remake" / "results", ROOT / "remake" / "reports", id="remake"),
]


def _tool():
    return pages


def _pending(results):
    """The results folder's remake declaration (``suite.record.pages.PENDING``)."""
    return pages.pending(results)


def _made_by_its_meta(results, name):
    """Every stored cell of a study carries a fingerprint its meta.json names for its method:
    the study was made by one code version."""
    meta = json.loads((results / name / "meta.json").read_text())
    prints = meta["code_fingerprints"]
    entries = json.loads((results / name / MANIFEST).read_text())["cells"]
    for entry in entries:
        method = entry["cell"].get("method")
        named = prints.get(method)
        named = named if isinstance(named, list) else [named]
        assert entry.get("code") in named, (
            f"{name}: cell {entry['key']} was made by code {entry.get('code')}, its meta.json "
            f"names {prints.get(method)} for {method!r}"
        )


def _finished(results):
    return [n for n in record_studies() if (results / n / "claims.json").is_file()]


def _page_advice(results) -> str:
    """What to do when a page differs: rewrite it, unless the store is damaged (then the files
    are at fault, and no page may be written from them)."""
    broken = [f"{name} {key}" for name, key, _ in pages.broken_cells(pages.audit(results))]
    if broken:
        return (
            f"the store is damaged ({', '.join(broken)}): restore it (git checkout -- "
            "results/NAME) or rerun the study; no page is written from a damaged store"
        )
    return "run: python -m suite.record pages --write"


def test_the_record_pages_hold_what_the_record_gives():
    advice = _page_advice(RESULTS)
    assert (ROOT / "docs" / "RECORD.md").read_text() == pages.record_page(RESULTS), advice
    held = pages.held_headline((ROOT / "README.md").read_text())
    assert held == pages.headline(RESULTS).strip(), advice
    allowed = pages.held((ROOT / ".gitignore").read_text(), pages.ALLOW_START, pages.ALLOW_END)
    assert allowed == pages.allow_list().strip(), advice


def test_the_record_page_shows_every_studys_figure_beside_its_claims_and_links_its_report():
    page = pages.record_page(RESULTS)
    for name in _finished(RESULTS):
        check = load_spec(name).check
        assert f"](../results/{name}/{check}.png)" in page, name
        assert (RESULTS / name / f"{check}.png").is_file()
        assert f"[notebook](../reports/{name}.ipynb)" in page, name


def _check_record(results, reports):
    """Assert what a committed record (or remake in progress) must be; return how many cells
    it stores."""
    from suite.study.fingerprint import study_fingerprints
    from suite.study.spec import expand

    rules = policy()
    stored = 0
    for name in _finished(results):
        meta = json.loads((results / name / "meta.json").read_text())
        assert meta["scale"] == "paper" and meta["seeds"] >= rules.min_seeds
        assert not meta["warnings"]
        assert meta["git_dirty"] is False and not meta["stale_cells_reused"]
        entries = json.loads((results / name / MANIFEST).read_text())["cells"]
        assert meta["cells"] == len(entries)
        stored += len(entries)
        if _pending(results):  # a declared remake: the code that made the cells, one version
            _made_by_its_meta(results, name)
        else:
            today = study_fingerprints(expand(load_spec(name), quick=False))
            assert meta["code_fingerprint"] == today["code_fingerprint"], (
                f"{name}: its meta.json names code {meta['code_fingerprint']}, today's code "
                f"gives its cells {today['code_fingerprint']}"
            )
        # each row stored once: the table, no per-cell copies and no second table
        assert (results / name / TABLE).is_file()
        assert not (results / name / "rows.csv.gz").exists(), f"{name}: rows stored twice"
        assert (
            not list((results / name).glob("cells/*"))
            or results != RESULTS
            or not _tracked(f"results/{name}/cells")
        ), f"{name}: its working area is committed"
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
        if p.is_file() and not {"quick", "cells"} & set(p.relative_to(results.parent).parts)
    )
    limit = rules.size_limit
    assert size < limit, f"the record is {size / 2**20:.1f} MiB, over {limit / 2**20:.0f} MiB"
    return stored


def _tracked(path):
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        return False
    done = subprocess.run(["git", "ls-files", path], cwd=ROOT, capture_output=True, text=True)
    return bool(done.stdout.strip())


@functools.cache
def _audited(results, name, sweep=True):
    """``audit_study``, once per test process for the committed record (it reads every table)."""
    return audit_study(results, name, sweep=sweep)


def _check_cells(results):
    """Every cell of every study's sweep is stored and verifies against today's code (its
    settings, key, checksum, count and fingerprint), none is stored beyond the sweep; on failure
    every study and cell is named, each finding as what it is (damaged, stale, missing, …)."""
    declared = _pending(results)
    found = {}
    for name in record_studies():
        if not (results / name / MANIFEST).is_file():
            continue
        found[name] = dict(_audited(results, name, sweep=not declared))
        if declared and (results / name / "meta.json").is_file():
            # a declared remake: cells made by the code their meta names are not today's
            _made_by_its_meta(results, name)
            found[name] = {k: w for k, w in found[name].items() if kind_of(w) != "stale"}
    bad = any(w is not None for cells in found.values() for w in cells.values())
    assert not bad, "the record does not verify:\n" + "\n".join(summary(found))


def _missing(results):
    """The studies of the record with no finished results in ``results``: the record checks
    look at the finished ones, so a study missing from a commit would otherwise pass unseen."""
    return [n for n in record_studies() if n not in _finished(results)]


def _ignored(root, names):
    """The files of the record's studies (``results/NAME/``, ``reports/NAME.*``) that
    ``root``'s .gitignore keeps out of a commit."""
    paths = [
        p
        for n in names
        for p in (f"results/{n}/claims.json", f"results/{n}/{TABLE}", f"reports/{n}.html")
    ]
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
    assert not ignored, (
        f".gitignore keeps {ignored} out of the record (python -m suite.record pages --write)"
    )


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
    assert _ignored(tmp_path, names) == [
        f"results/{names[0]}/claims.json",
        f"results/{names[0]}/{TABLE}",
    ]
    (tmp_path / ".gitignore").write_text(f"results/*/\n{kept}!results/{names[0]}/\n")
    assert _ignored(tmp_path, names) == []


@pytest.mark.parametrize("results, reports", RECORDS)
def test_the_record_is_paper_scale_stored_once_and_small(results, reports):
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
    found = {n: _audited(results, n) for n in _finished(results)}
    stale = sum(kind_of(w) == "stale" for cells in found.values() for w in cells.values())
    declared = _pending(results)
    if declared:
        assert stale, "remake_pending.json declares a remake, but every cell is today's"
        assert {"why", "until", "by"} <= set(declared)
    else:
        assert not stale, "stored cells are not today's and no remake is declared:\n" + "\n".join(
            summary(found)
        )


def _copy_study(tmp_path, at_most=400):
    """The committed record's smallest finished study, copied to a results folder of its own;
    its name."""
    finished = [n for n in _finished(RESULTS) if (RESULTS / n / TABLE).is_file()]
    if not finished:
        pytest.skip("no study of the committed record is finished")
    name = min(finished, key=lambda n: (RESULTS / n / TABLE).stat().st_size)
    results = tmp_path / "results"
    (results / name).mkdir(parents=True)
    for file in (TABLE, MANIFEST, "meta.json", "claims.json"):
        shutil.copy(RESULTS / name / file, results / name / file)
    if _pending(RESULTS):  # the record awaits its remake: its checks, on the copies
        shutil.copy(RESULTS / "remake_pending.json", results / "remake_pending.json")
    return results, name


def test_the_record_checks_name_damage_staleness_and_missing_cells_apart(tmp_path):
    """The checks above, on a copy of a committed study where the answer is known, both ways:
    a stale cell, a damaged row, a missing cell and a foreign one are each named as such."""
    import lzma

    results, name = _copy_study(tmp_path)
    found = {name: audit_study(results, name)}
    assert all(w is None for w in found[name].values())
    manifest = results / name / MANIFEST
    doc = json.loads(manifest.read_text())
    keys = [e["key"] for e in doc["cells"]]
    # a cell whose code fingerprint is not the one today's code gives it
    doc["cells"][1]["code"] = "0123456789abcdef"
    manifest.write_text(json.dumps(doc))
    found = audit_study(results, name)
    assert kind_of(found[keys[1]]) == "stale" and "0123456789abcdef" in found[keys[1]]
    # a byte changed in the first cell's rows
    table = results / name / TABLE
    text = lzma.decompress(table.read_bytes()).decode()
    lines = text.split("\n")
    lines[1] = lines[1][:-1] + ("1" if lines[1][-1] != "1" else "2")
    table.write_bytes(lzma.compress("\n".join(lines).encode()))
    found = audit_study(results, name)
    assert kind_of(found[keys[0]]) == "damaged" and "checksum" in found[keys[0]]
    # a cell of the sweep left out of the manifest: missing; one no sweep holds: foreign
    entry = doc["cells"].pop()
    doc["cells"].insert(0, {**doc["cells"][0], "key": "ffffffffffffffff"})
    manifest.write_text(json.dumps(doc))
    found = audit_study(results, name)
    assert kind_of(found[entry["key"]]) == "missing"
    assert kind_of(found["ffffffffffffffff"]) in ("mismatched", "foreign")
    lines = summary({name: found})
    text = "\n".join(lines)
    for what in ("damaged", "stale", "missing"):
        assert f"{name}: 1 {what}" in text or f" {what}:" in text, text
    assert lines[-1].startswith("the record:")


def test_a_meta_naming_other_code_fails_the_record_check(tmp_path):
    name = _finished(RESULTS)[0] if _finished(RESULTS) else pytest.skip("no finished study")
    results, reports = tmp_path / "results", tmp_path / "reports"
    shutil.copytree(RESULTS / name, results / name, ignore=shutil.ignore_patterns("cells"))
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
    # rows stored twice
    meta.write_text(json.dumps(data))
    (results / name / "rows.csv.gz").write_bytes(b"")
    with pytest.raises(AssertionError, match="rows stored twice"):
        _check_record(results, reports)


def test_a_page_is_never_written_from_a_damaged_store(tmp_path, monkeypatch):
    """``pages --write`` refuses, naming the cell, when a stored cell is damaged; the page text
    and the pages test's advice name the damage as damage, not as a change of code."""
    import lzma

    results, name = _copy_study(tmp_path)
    assert _page_advice(results).startswith("run: python -m suite.record pages --write")
    table = results / name / TABLE
    text = lzma.decompress(table.read_bytes()).decode()
    table.write_bytes(lzma.compress(text[:-30].encode()))
    monkeypatch.setattr(pages, "record_studies", lambda: [name])
    said = pages.provenance(results)
    assert "stored cell is damaged" in said or "stored cells are damaged" in said
    assert "do not verify against this checkout's code" not in said
    assert _page_advice(results).startswith("the store is damaged") and name in _page_advice(
        results
    )
    for target in ("RECORD", "README", "GITIGNORE"):
        monkeypatch.setattr(pages, target, tmp_path / f"{target}.never")
    with pytest.raises(ValueError, match=f"damaged.*{name}"):
        pages.write(results)
    assert not list(tmp_path.glob("*.never"))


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
    with pytest.raises(ValueError, match="headline claim"):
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


def test_the_policy_lists_the_shipped_studies_of_the_record_in_figure_order():
    """The policy's studies are the shipped specs that are part of the record (``record`` not
    false), in figure order: a spec and the policy cannot drift apart."""
    from suite.study.spec import STUDIES_DIR, flagged_studies

    assert list(policy().studies) == flagged_studies(STUDIES_DIR)
    assert record_studies() == list(policy().studies)


@pytest.mark.skipif(shutil.which("git") is None, reason="no git")
def test_a_run_with_nothing_to_do_changes_no_committed_file(tmp_path):
    """The first command a user runs, on the record as committed: ``python -m suite.study
    scaling`` reuses every cell and changes no file (not meta.json's commit, not the figures,
    not the report); ``git status --porcelain`` stays empty."""
    import sys

    name = "scaling"
    if name not in _finished(RESULTS):
        pytest.skip(f"{name} is not finished in the record")
    found = {name: _audited(RESULTS, name)}
    if any(why is not None for why in found[name].values()):  # a run would rerun them: hours
        pytest.fail(
            "the record does not verify, so a run would run cells:\n" + "\n".join(summary(found))
        )
    (tmp_path / "results").mkdir()
    shutil.copytree(
        RESULTS / name, tmp_path / "results" / name, ignore=shutil.ignore_patterns("cells")
    )
    (tmp_path / "reports").mkdir()
    for suffix in (".ipynb", ".html"):
        shutil.copy(REPORTS / f"{name}{suffix}", tmp_path / "reports" / f"{name}{suffix}")
    (tmp_path / ".gitignore").write_text((ROOT / ".gitignore").read_text())
    git = ["git", "-c", "user.email=ci@example.org", "-c", "user.name=ci"]
    subprocess.run(["git", "init", "-q"], cwd=tmp_path, check=True)
    subprocess.run([*git, "add", "-A"], cwd=tmp_path, check=True)
    subprocess.run([*git, "commit", "-qm", "the record"], cwd=tmp_path, check=True)
    done = subprocess.run(
        [sys.executable, "-m", "suite.study", name, "--no-progress"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    assert "nothing written" in done.stdout
    status = subprocess.run(
        ["git", "status", "--porcelain"], cwd=tmp_path, capture_output=True, text=True
    )
    assert status.stdout == "", f"a run that ran nothing changed:\n{status.stdout}"
