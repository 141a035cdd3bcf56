"""A contributor's first hour (issue 51, item 4): `make demo` installs once and prints the verdicts
it reached; the plugin tests and the marker clash are in tests/test_plugins.py and
tests/test_claims.py."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import time
from pathlib import Path

import pytest

from suite.study.__main__ import MAX_PRINTED, verdict_lines

ROOT = Path(__file__).resolve().parents[1]


def _claims(n: int) -> list[dict]:
    verdicts = ["confirmed", "refuted", "inconclusive"]
    return [{"claim": f"claim {i}", "verdict": verdicts[i % 3]} for i in range(n)]


def test_a_run_prints_its_verdicts(tmp_path):
    path = tmp_path / "claims.json"
    assert verdict_lines(path, []) == []  # no claims written: nothing printed
    path.write_text(json.dumps(_claims(4)))
    lines = verdict_lines(path, [])
    assert lines[0].startswith("verdicts: 4 claims, 2 confirmed, 1 refuted, 1 inconclusive")
    assert lines[1:] == [
        "  ✓ confirmed: claim 0",
        "  ✗ refuted: claim 1",
        "  ? inconclusive: claim 2",
        "  ✓ confirmed: claim 3",
    ]
    path.write_text(json.dumps(_claims(MAX_PRINTED + 5)))  # a large study: its headline only
    lines = verdict_lines(path, ["claim 4", "claim 9"])
    assert lines[1:] == ["  ✗ refuted: claim 4", "  ✓ confirmed: claim 9"]


@pytest.mark.skipif(shutil.which("make") is None, reason="no make on this machine")
def test_make_demo_installs_only_when_the_project_changed(tmp_path):
    shutil.copy(ROOT / "Makefile", tmp_path / "Makefile")
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    (tmp_path / ".venv" / "bin").mkdir(parents=True)
    (tmp_path / ".venv" / "bin" / "python").write_text("")
    env = {k: v for k, v in os.environ.items() if not k.startswith("MAKE")}

    def planned() -> str:
        return subprocess.run(
            ["make", "-n", "demo"], cwd=tmp_path, env=env, capture_output=True, text=True
        ).stdout

    assert "pip install" in planned()  # a fresh checkout installs first
    stamp = tmp_path / ".venv" / ".installed"
    stamp.write_text("")
    later = time.time() + 10
    os.utime(stamp, (later, later))
    assert "pip install" not in planned() and "suite.study distribution" in planned()
    os.utime(tmp_path / "pyproject.toml", (later + 10, later + 10))  # the project changed
    assert "pip install" in planned()
