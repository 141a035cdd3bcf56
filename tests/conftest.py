"""Shared set-up of the tests: one thread per process, the ``slow`` lane, and the tiny study spec.

``make test`` runs the fast lane (``-m "not slow"``) on both cores; ``make test-all`` runs every
test, the ones marked ``slow`` too (studies run whole, the regression study, learning margins,
the wheel, record verification, long simulations).
"""

import os

import pytest

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

#: the smallest study worth running: RW and SSPG on a 6×6 world, two seeds of two episodes
TINY_SPEC = """
kind = "evaluate"
check = "objectives"
figure = "test"
claim = "SSPG beats RW."

[world]
height = 6
width = 6
n_robots = 2
budget = 4
starts = "random"

[paper]
seeds = 2
episodes = 2
methods = ["rw", "sspg"]

[quick]
seeds = 2
episodes = 2
methods = ["rw", "sspg"]
"""


@pytest.fixture
def tiny_spec() -> str:
    """The text of the tiny study spec (``TINY_SPEC``)."""
    return TINY_SPEC


@pytest.fixture
def tiny_studies(tmp_path):
    """A studies folder holding ``tiny.toml``."""
    folder = tmp_path / "studies"
    folder.mkdir(exist_ok=True)
    (folder / "tiny.toml").write_text(TINY_SPEC)
    return folder
