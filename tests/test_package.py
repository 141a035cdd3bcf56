"""The package as installed: the wheel holds the studies, the baseline, the bench figures and the
licence, and works from an empty folder, writing there and not into the installed package."""

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from conftest import TINY_SPEC

from suite.bench import FILES as BENCH_FILES
from suite.study.baseline import BASELINE
from suite.study.dryrun import BENCH_DIR
from suite.study.spec import STUDIES_DIR

REPO = Path(__file__).resolve().parents[1]
SOURCE = ["pyproject.toml", "README.md", "LICENSE"]


pytestmark = [
    pytest.mark.slow,  # builds and installs the wheel
    pytest.mark.skipif(not (REPO / "pyproject.toml").is_file(), reason="needs the source checkout"),
]


def test_the_shipped_bench_figures_are_those_of_results_bench():
    for name in BENCH_FILES:
        checkout = (REPO / "results" / "bench" / name).read_bytes()
        assert (BENCH_DIR / name).read_bytes() == checkout, (
            f"suite/data/bench/{name} differs from results/bench/{name}: after a bench run, "
            "cp results/bench/*.csv suite/data/bench/"
        )


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    """A wheel built from a copy of the checkout (building in place would write build/ there)."""
    pytest.importorskip("setuptools", reason="--no-build-isolation builds with this setuptools")
    tmp = tmp_path_factory.mktemp("wheel")
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    shutil.copytree(REPO / "suite", tmp / "src" / "suite", ignore=ignore)
    for name in SOURCE:
        shutil.copy2(REPO / name, tmp / "src" / name)
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", str(tmp / "src"), "--no-deps"]
        + ["--no-build-isolation", "--no-cache-dir", "-q", "-w", str(tmp / "dist")],
        check=True,
        capture_output=True,
    )
    (path,) = (tmp / "dist").glob("mfis_suite-*.whl")
    return path


def test_the_wheel_holds_studies_baseline_bench_and_licence(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    studies = {f"suite/studies/{p.name}" for p in STUDIES_DIR.glob("*.toml")}
    assert len(studies) >= 6 and studies <= names
    assert "suite/data/regression/baseline.json" in names
    assert {f"suite/data/bench/{n}" for n in BENCH_FILES} <= names
    assert any(n.split("/")[0].endswith(".dist-info") and n.endswith("/LICENSE") for n in names)
    assert not any(n.startswith(("results/", "reports/", "studies/", "tests/")) for n in names)


def test_the_installed_package_runs_from_an_empty_folder(wheel, tmp_path):
    site, empty = tmp_path / "site", tmp_path / "empty"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "--no-cache-dir", "-q"]
        + ["--target", str(site), str(wheel)],
        check=True,
        capture_output=True,
    )
    installed = sorted(site.rglob("*"))
    empty.mkdir()
    env = {**os.environ, "PYTHONPATH": str(site), "PYTHONDONTWRITEBYTECODE": "1"}

    def study(*args):
        return subprocess.run(
            [sys.executable, "-m", "suite.study", *args],
            cwd=empty,
            env=env,
            capture_output=True,
            text=True,
            check=True,
        ).stdout

    out = study("distribution", "--quick", "--dry-run")
    assert "distribution (Fig. 6, quick): 15 cells" in out
    assert f"bench learners.csv: {site / 'suite' / 'data' / 'bench' / 'learners.csv'}" in out
    assert list(empty.iterdir()) == []  # a dry run writes nothing
    (empty / "studies").mkdir()
    (empty / "studies" / "tiny.toml").write_text(TINY_SPEC)
    study("tiny", "--quick", "--no-report", "--no-progress")
    assert (empty / "results" / "tiny" / "quick" / "rows.csv.xz").is_file()
    assert sorted(site.rglob("*")) == installed  # nothing written into the installed package
    check = "import suite.study.baseline as b; print(b.BASELINE, b.BASELINE.is_file())"
    found = subprocess.run(
        [sys.executable, "-c", check], cwd=empty, env=env, capture_output=True, text=True
    ).stdout.split()
    assert found == [str(site / BASELINE.relative_to(REPO)), "True"]
