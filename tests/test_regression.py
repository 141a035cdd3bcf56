"""CI regression on reward: the regression study must reproduce results/regression/baseline.json.

Refresh the baseline (and read the diff it prints) with
``python -m suite.study regression --update-baseline``.

* Heuristics (RW, lawnmower, SSPG) are deterministic functions of the world, the rewards and the
  seeding: their team objective must match the baseline to 1e-9 nats in every seed × episode.
* Learners: each of the 3 seeds is deterministic on one machine, but a change anywhere in the
  training path (a new default, a library update, another BLAS) reshuffles the randomness. The
  baseline records the per-seed objectives; their seed-to-seed standard deviation sd measures that
  randomness. The mean over 3 seeds then varies with standard error sd/√3, so requiring
  mean ≥ baseline mean − 2·sd allows 3.5 standard errors (a false alarm well under 1 in 1,000)
  while a learner that stops learning (falling towards RW) fails.
* The whole study is deterministic: two runs give identical rows.
"""

import json

import pandas as pd
import pytest

from suite.study import run_study
from suite.study.baseline import BASELINE, baseline_from_rows

WALL = ["episode_seconds", "train_seconds"]


def _run(folder):
    out = run_study(
        "regression", quick=True, workers=2, results_dir=folder, reports_dir=None, progress=False
    )
    return pd.read_csv(out / "rows.csv")


@pytest.fixture(scope="module")
def first(tmp_path_factory):
    return _run(tmp_path_factory.mktemp("regression_first"))


@pytest.fixture(scope="module")
def second(tmp_path_factory):
    return _run(tmp_path_factory.mktemp("regression_second"))


@pytest.fixture(scope="module")
def baseline():
    assert BASELINE.is_file(), "run: python -m suite.study regression --update-baseline"
    return json.loads(BASELINE.read_text())


def test_heuristics_reproduce_the_baseline_exactly(first, baseline):
    now = baseline_from_rows(first)
    assert set(now["heuristics"]) == set(baseline["heuristics"])
    for method, values in baseline["heuristics"].items():
        for episode, value in values.items():
            assert now["heuristics"][method][episode] == pytest.approx(value, abs=1e-9), (
                method,
                episode,
            )


def test_learners_reach_their_baseline(first, baseline):
    now = baseline_from_rows(first)
    assert set(now["learners"]) == set(baseline["learners"])
    rw = sum(baseline["heuristics"]["rw"].values()) / len(baseline["heuristics"]["rw"])
    for method, record in baseline["learners"].items():
        floor = record["mean"] - 2 * record["sd"]
        got = now["learners"][method]["mean"]
        assert got >= floor, f"{method}: {got:.3f} < {record['mean']:.3f} − 2 × {record['sd']:.3f}"
        assert record["mean"] > rw  # the baseline itself is a learner that learned


def test_the_study_is_deterministic(first, second):
    cols = [c for c in first.columns if c not in WALL]
    assert first[cols].equals(second[cols])
