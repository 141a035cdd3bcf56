"""Reports as a reader sees them: outputs only, rounded numbers, missing and infinite values
marked, a banner on quick runs, and a kernel that starts without a plain-TCP warning. Built from a
tiny synthetic results folder (no study run); each build starts one kernel (~3 s)."""

import contextlib
import json
import math
import os
import re
import sys
import tempfile
from html.parser import HTMLParser

import pandas as pd
import pytest

from suite.env import EnvConfig
from suite.schema import config_columns
from suite.study import load_spec, tables
from suite.study.report import build_report

SPEC = """
kind = "evaluate"
check = "distribution"
figure = "Fig. 6"
claim = "Rewards vary up to 2.5×."
deviations = ["a team budget, not one per robot", "timed on a CPU core, not a GPU"]

[world]
n_robots = 2

[paper]
seeds = 2
methods = ["rw", "sspg"]

[quick]
seeds = 2
methods = ["rw", "sspg"]
"""

#: a finite record (its numbers as claims.json holds them) and an infinite one
CLAIMS = [
    {
        "claim": "Rewards vary by at most 2.5×",
        "statistic": "median max/min",
        "value": 41.318767250215544,
        "threshold": 2.5,
        "verdict": "inconclusive",
        "detail": {
            "by_seed": [3.946644491563886, 110.12836784683964],
            "ci_low": -74.67325908836675,
            "ci_high": 342.55543539270985,
            "interval": "95% Hall t-interval over seeds",
        },
    },
    {
        "claim": "A robot earned nothing",
        "statistic": "median max/min",
        "value": math.inf,
        "threshold": 6.0,
        "verdict": "refuted",
        "detail": {
            "by_seed": [2.0, math.inf],
            "p90_by_seed": [math.nan, 3.0],
            "ci_low": math.nan,
            "ci_high": math.nan,
            "interval": "95% Hall t-interval over seeds",
        },
    },
]


def _results(folder, scale):
    """rows.csv.gz (budget unset: NaN; one row's nugget inf, a value no real run has), meta.json
    and claims.json, as the runner writes them."""
    folder.mkdir(parents=True)
    config = config_columns(EnvConfig(n_robots=2, budget_pct=50.0))
    rows = pd.DataFrame(
        [
            {"method": "rw", **config, "objective": 12.3456},
            {"method": "sspg", **config, "nugget": math.inf, "objective": 20.1},
        ]
    )
    rows.to_csv(folder / "rows.csv.xz", index=False)
    meta = {
        "scale": scale,
        "seeds": 2,
        "cells": 2,
        "cells_run_now": 2,
        "warnings": [],
        "inputs": ["paper"],
        "executor": "local",
        "workers": 1,
        "wall_seconds_this_run": 3.21,
        "cell_wall_seconds_total": 2.5,
        "code_fingerprint": "abc123",
        "versions": {"numpy": "2.0"},
        "git_commit": "deadbeef",
        "hardware": {"machine": "x86_64", "cores": 2, "python": "3.11"},
        "lengthscale_note": "a note",
    }
    (folder / "meta.json").write_text(json.dumps(meta))
    (folder / "claims.json").write_text(json.dumps(CLAIMS))  # NaN and Infinity, as json writes


class _Text(HTMLParser):
    """The text a reader sees (no script or style) and the cells of every table."""

    def __init__(self):
        super().__init__()
        self.skip, self.text, self.cells, self._cell = 0, [], [], None

    def handle_starttag(self, tag, attrs):
        self.skip += tag in ("script", "style")
        if tag in ("td", "th"):
            self._cell = []

    def handle_endtag(self, tag):
        self.skip -= tag in ("script", "style")
        if tag in ("td", "th") and self._cell is not None:
            self.cells.append("".join(self._cell).strip())
            self._cell = None

    def handle_data(self, data):
        if not self.skip:
            self.text.append(data)
            if self._cell is not None:
                self._cell.append(data)


@pytest.fixture(scope="module", params=["quick", "paper"])
def report(request, tmp_path_factory):
    """(scale, html, parsed html, ipynb, what the build printed on stdout and stderr)."""
    home = tmp_path_factory.mktemp(request.param)
    (home / "studies").mkdir()
    (home / "studies" / "tiny.toml").write_text(SPEC)
    spec = load_spec("tiny", home / "studies")
    _results(home / "results", request.param)
    with _fd_output() as printed:
        ipynb, html = build_report(spec, home / "results", home / "reports")
    parsed = _Text()
    parsed.feed(html.read_text())
    return request.param, html.read_text(), parsed, json.loads(ipynb.read_text()), printed[0]


@contextlib.contextmanager
def _fd_output():
    """What is written to file descriptors 1 and 2 inside the block (the kernel is a child
    process: its warnings bypass sys.stderr); a one-item list, filled on exit."""
    saved = {fd: os.dup(fd) for fd in (1, 2)}
    files = {fd: tempfile.TemporaryFile() for fd in (1, 2)}
    printed: list[str] = []
    sys.stdout.flush(), sys.stderr.flush()
    try:
        for fd, f in files.items():
            os.dup2(f.fileno(), fd)
        yield printed
    finally:
        sys.stdout.flush(), sys.stderr.flush()
        for fd, f in files.items():
            os.dup2(saved[fd], fd)
            os.close(saved[fd])
            f.seek(0)
            printed.append(f.read().decode(errors="replace"))
            f.close()
        printed[:] = ["\n".join(printed)]


def test_the_report_states_where_the_study_departs_from_the_paper(report):
    _, _, parsed, _, _ = report
    text = " ".join(parsed.text)
    assert "Where this study departs from the paper" in text
    assert "a team budget, not one per robot" in text and "timed on a CPU core, not a GPU" in text


def test_html_shows_outputs_and_no_code(report):
    _, html, parsed, nb, _ = report
    assert "import json" not in html and "tables.claims_frame" not in html
    text = " ".join(parsed.text)
    assert 'class="jp-InputPrompt' not in html and 'class="jp-OutputPrompt' not in html
    assert not re.search(r"(In|Out)\s*\[\d*\]", text)  # no prompts in what a reader sees
    assert "2 rows from 2 cells" in text  # the first cell's output is kept
    code = "".join("".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "code")
    assert "import json" in code  # the notebook keeps its code, to rerun
    outputs = [o for c in nb["cells"] if c["cell_type"] == "code" for o in c["outputs"]]
    assert outputs and not [o for o in outputs if o["output_type"] == "error"]


def test_numbers_rounded_and_missing_or_infinite_values_marked(report):
    _, _, parsed, _, _ = report
    text = " ".join(parsed.text)
    assert not re.findall(r"\b(?:nan|inf|infinity|none)\b", text, re.IGNORECASE)
    assert not [c for c in parsed.cells if c.lower() in {"nan", "inf", "-inf", "none", "null"}]
    cells = set(parsed.cells)
    # the finite record, to 3 significant figures; the infinite one as ∞ with no interval
    assert {"41.3", "[-74.7, 343]", "2.5", "3.95, 110"} <= cells
    assert {"∞", "—", "2, ∞", "—, 3", "6"} <= cells
    assert "41.318767" not in text and "342.555" not in text
    # the config: budget unset (—), nugget 1e-06 as 1e-6, the contrived inf nugget as ∞
    assert {"budget", "1e-6", "50"} <= cells
    assert "∞: unbounded" in text and "—: not set" in text and "—: no value" in text
    # provenance as a table, not a dict
    assert {"git commit", "deadbeef", "numpy 2.0", "x86_64, 2 cores, Python 3.11"} <= cells
    assert "{'" not in text and "'versions'" not in text


def test_quick_banner_only_at_quick_scale(report):
    scale, _, parsed, _, _ = report
    text = " ".join(parsed.text)
    banner = "Quick scale: a smoke test, not the paper-scale record."
    if scale == "quick":
        assert banner in text and "python -m suite.study tiny" in text
        assert text.index(banner) < text.index("Claim tested")
    else:
        assert banner not in text and "--quick" not in text


def test_kernel_starts_without_the_plain_tcp_warning(report):
    printed = report[4]
    assert "without encryption" not in printed and "WARNING" not in printed


@pytest.mark.parametrize(
    "x, text",
    [
        (41.318767250215544, "41.3"),
        (-0.5419, "-0.542"),
        (342.55543539270985, "343"),
        (999.7, "1000"),
        (4253, "4253"),
        (12345.6, "12346"),
        (50.0, "50"),
        (1e-6, "1e-6"),
        (0.00123, "0.00123"),
        (0.0, "0"),
        (math.nan, "—"),
        (None, "—"),
        (math.inf, "∞"),
        (-math.inf, "−∞"),
        (True, "yes"),
    ],
)
def test_number(x, text):
    assert tables.number(x) == text


def test_values_and_intervals():
    assert tables.value([1.23456, math.nan, math.inf]) == "1.23, —, ∞"
    assert tables.value("") == "—" and tables.value("paper") == "paper"
    assert tables.interval({"ci_low": math.nan, "ci_high": math.nan}) == "—"
    assert tables.interval({}) == "—"
    assert tables.interval({"ci_low": 1.2649, "ci_high": 4.2}) == "[1.26, 4.2]"
    assert tables.verdict_counts(CLAIMS) == "2 claim records: 1 inconclusive, 1 refuted"
    assert tables.legend(pd.DataFrame({"a": ["1", "2"]})) == ""


def test_the_claims_table_shows_each_protocol_only_where_records_differ():
    shared = [dict(c, protocol="random starts; 5 seeds") for c in CLAIMS]
    assert "protocol" not in tables.claims_frame(shared).columns  # the study's, shown above
    own = [dict(shared[0], protocol="the paper's: best of N"), shared[1]]
    frame = tables.claims_frame(own)
    assert frame["protocol"].tolist() == ["the paper's: best of N", "random starts; 5 seeds"]
    detail = tables.detail_frame(own[0])
    assert ["protocol", "the paper's: best of N"] in detail.values.tolist()


def test_a_record_over_settings_reads_as_a_count_not_a_bare_number():
    """A "for more than three robots, in every setting" record's value is a count of settings:
    the table says how many of how many were confirmed, refuted and inconclusive."""
    summary = {
        "claim": "beats SSPG for more than three robots, in every setting",
        "statistic": "settings confirmed",
        "value": 0,
        "threshold": 6,
        "verdict": "inconclusive",
        "detail": {"refuted_settings": 2, "inconclusive_settings": 4},
    }
    row = tables.claims_frame([summary, CLAIMS[0]]).iloc[0]
    assert row["value"] == "0 of 6 confirmed, 2 refuted, 4 inconclusive"
    assert row["threshold"] == "all 6" and row["interval"] == "—"
    other = tables.claims_frame([CLAIMS[0]]).iloc[0]
    assert other["value"] == tables.number(CLAIMS[0]["value"])
    assert tables.settings_count(CLAIMS[0]) == ""
