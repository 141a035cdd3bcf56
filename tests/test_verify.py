"""``python -m suite.record verify`` reruns stored cells and compares their rows with the stored
ones, and ``rekey`` stamps today's keys and fingerprints without rerunning; on copies of a
committed study, both ways: a tampered row is found, named by cell and column."""

import json
import lzma
import shutil
from pathlib import Path

import pandas as pd
import pytest

from suite.record.__main__ import main
from suite.record.audit import audit_study, kind_of
from suite.record.verify import compare
from suite.study.store import MANIFEST
from suite.study.table import TABLE, block_checksum, load_rows

ROOT = Path(__file__).resolve().parents[1]
STUDY = "distribution"  # small, with cells of a second or less (the baselines')
CHEAP = "2"  # --max-cell-seconds: the cells drawn take at most this long when recorded


@pytest.fixture
def copy(tmp_path):
    """The committed study, copied to a results folder of its own."""
    if not (ROOT / "results" / STUDY / MANIFEST).is_file():
        pytest.skip(f"the committed {STUDY} study is not in the record")
    results = tmp_path / "results"
    shutil.copytree(
        ROOT / "results" / STUDY, results / STUDY, ignore=shutil.ignore_patterns("cells")
    )
    return results


def _verify(results, *extra):
    args = ["--results", str(results), "verify", "--study", STUDY, "--max-cell-seconds", CHEAP]
    return main([*args, *extra])


def test_drawn_cells_rerun_to_the_stored_rows(copy, capsys):
    assert _verify(copy, "--sample", "2", "--seed", "3") == 0
    out = capsys.readouterr().out
    assert "2 cells drawn with --seed 3" in out and "2 of 2 the same" in out
    assert out.count(": same (") == 2


def test_a_tampered_row_is_found_naming_the_cell_and_the_column(copy, capsys):
    """A value changed in the table, its checksum made to match (so the store cannot see it):
    only a rerun finds it, and says where."""
    manifest = copy / STUDY / MANIFEST
    doc = json.loads(manifest.read_text())
    cheap = [e for e in doc["cells"] if e["wall_seconds"] <= float(CHEAP)]
    target = cheap[0]
    rows = load_rows(copy / STUDY)
    mine = rows.index[rows["cell"] == target["key"]]
    rows.loc[mine[0], "objective"] = rows.loc[mine[0], "objective"] + 1e-6
    # write the table again with the tampered value, every block's checksum recomputed
    from suite.study.table import compress, encode_table

    frames = [rows[rows["cell"] == e["key"]] for e in doc["cells"]]
    text, sums = encode_table(frames)
    (copy / STUDY / TABLE).write_bytes(compress(text))
    for entry, digest in zip(doc["cells"], sums):
        entry["sha256"] = digest
    manifest.write_text(json.dumps(doc))
    assert all(why is None for why in audit_study(copy, STUDY).values())  # the store sees none
    assert _verify(copy, "--cell", target["key"]) == 1
    out = capsys.readouterr().out
    assert f"{STUDY} {target['key']}" in out and "DIFFERENT: objective: row 0" in out
    assert "0 of 1 the same" in out


def test_bad_requests_are_refused_in_one_line(copy, capsys):
    assert _verify(copy, "--cell", "ffffffffffffffff") == 1
    assert "no stored cell ['ffffffffffffffff']" in capsys.readouterr().err
    assert main(["--results", str(copy), "verify", "--study", "nowhere"]) == 1
    assert "--study must be among the record's" in capsys.readouterr().err
    assert _verify(copy, "--sample", "0") == 1
    assert "--sample must be an integer ≥ 1, got 0" in capsys.readouterr().err


def test_rekey_stamps_todays_fingerprint_without_rerunning_and_keeps_every_row(copy):
    manifest = copy / STUDY / MANIFEST
    doc = json.loads(manifest.read_text())
    before = load_rows(copy / STUDY)
    doc["cells"][0]["code"] = "0123456789abcdef"  # made by other code
    manifest.write_text(json.dumps(doc))
    found = audit_study(copy, STUDY)
    assert kind_of(found[doc["cells"][0]["key"]]) == "stale"
    assert main(["--results", str(copy), "rekey", "--study", STUDY, "--no-report"]) == 0
    assert all(why is None for why in audit_study(copy, STUDY).values())
    pd.testing.assert_frame_equal(load_rows(copy / STUDY), before)
    meta = json.loads((copy / STUDY / "meta.json").read_text())
    assert meta["rekeyed"][-1]["cells"] == len(doc["cells"])


def test_the_comparison_tolerates_last_bit_rounding_and_an_empty_column_of_others():
    """Floats agree to the policy's tolerance (the same code on another CPU can round a
    reduction's last bits differently); a column the table holds for other cells, empty in
    this one, is not a difference; a real change and a missing row are."""
    stored = pd.DataFrame({"objective": [1.0, 2.0], "decoding": [None, None], "seed": [0, 0]})
    fresh = pd.DataFrame({"objective": [1.0 + 1e-15, 2.0], "seed": [0, 0]})
    assert compare(stored, fresh) == []
    assert compare(stored, fresh.assign(objective=[1.0 + 1e-9, 2.0])) == [
        "objective: row 0: stored 1.0 != rerun 1.000000001"
    ]
    assert compare(stored, fresh.iloc[:1]) == ["rows: stored 2, the rerun 1"]
    assert compare(stored.assign(decoding=["a", None]), fresh)[0].startswith("columns")


def test_a_block_checksum_covers_every_byte():
    lines = ["a,b", "1,2"]
    assert block_checksum(lines) != block_checksum(["a,b", "1,3"])
    assert lzma.decompress(lzma.compress(b"x")) == b"x"
