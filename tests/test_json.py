"""Standard JSON (issue 33, item 4): every JSON the suite writes parses strictly (no NaN or
Infinity tokens, which JavaScript's JSON.parse and jq refuse), committed files included; a claim
without an interval says why."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from suite.io import json_text, standard_json, write_json_atomic
from suite.study.claims import record
from suite.study.runner import run_study
from suite.study.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]


def _strict(text: str):
    def refuse(token):
        raise ValueError(f"not standard JSON: {token}")

    return json.loads(text, parse_constant=refuse)


def test_standard_json_has_no_nan_or_infinity_and_reads_back():
    data = {"a": float("nan"), "b": [np.float32(np.inf), -math.inf, np.int64(3)], "c": (1.5,)}
    assert standard_json(data) == {"a": None, "b": ["inf", "-inf", 3], "c": [1.5]}
    text = json_text(data)
    assert _strict(text)["b"][0] == "inf" and float(_strict(text)["b"][1]) == -math.inf
    with pytest.raises(ValueError, match="not standard JSON: NaN"):  # the check can fail
        _strict(json.dumps(data, default=float))


def test_a_claim_without_an_interval_says_why():
    claim = record("x beats y", "difference", 1.0, 0.0, "inconclusive", ci_low=np.nan, ci_high=2.0)
    assert "too few seeds" in claim["detail"]["no_interval"]
    assert (
        "no_interval"
        not in record("x", "d", 1.0, 0.0, "confirmed", ci_low=0.5, ci_high=2.0)["detail"]
    )


def test_every_committed_claims_and_meta_json_parses_strictly():
    found = [
        p
        for folder in (ROOT / "results", ROOT / "remake")
        if folder.is_dir()
        for p in folder.rglob("*.json")
        if p.name in ("claims.json", "meta.json", "remake_pending.json")
    ]
    assert found, "no committed claims.json or meta.json"
    for path in found:
        _strict(path.read_text())


def test_a_one_seed_run_writes_strict_json_and_explains_its_missing_intervals(tmp_path, tiny_spec):
    (tmp_path / "studies").mkdir()
    (tmp_path / "studies" / "tiny.toml").write_text(tiny_spec)
    spec = load_spec("tiny", tmp_path / "studies")
    out = run_study(
        "tiny",
        quick=True,
        seeds=1,
        results_dir=tmp_path / "r",
        reports_dir=None,
        progress=False,
        spec=spec,
    )
    claims = _strict((out / "claims.json").read_text())
    _strict((out / "meta.json").read_text())
    lonely = [c for c in claims if c["detail"].get("ci_low", 0) is None]
    assert lonely and all("too few seeds" in c["detail"]["no_interval"] for c in lonely)
    assert all(c["protocol"].endswith("1 seed × 2 episodes") for c in claims)


def test_a_models_config_json_is_standard_json(tmp_path):
    write_json_atomic(tmp_path / "c.json", {"loss": float("nan")})
    assert _strict((tmp_path / "c.json").read_text()) == {"loss": None}


def test_a_figure_that_fails_midway_leaves_the_previous_one_whole(tmp_path, monkeypatch):
    """Issue 33, item 5: figures go through the atomic writer, as every other file does."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.figure import Figure

    from suite.study.figures import write_figures

    fig = plt.figure()
    plt.plot([0, 1], [0, 1])
    write_figures([(fig, "f")], tmp_path)
    before = (tmp_path / "f.pdf").read_bytes()
    real = Figure.savefig

    def full_disk(self, fname, *args, **kwargs):  # a part written, then the disk is full
        if str(fname).endswith(".pdf"):
            Path(fname).write_bytes(b"%PDF-1.4 trunc")
            raise OSError(28, "No space left on device")
        return real(self, fname, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", full_disk)
    fig = plt.figure()
    plt.plot([1, 0], [0, 1])
    with pytest.raises(OSError, match="No space left"):
        write_figures([(fig, "f")], tmp_path)
    assert (tmp_path / "f.pdf").read_bytes() == before  # the previous figure, whole
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.pdf", "f.png"]  # no temp file left
