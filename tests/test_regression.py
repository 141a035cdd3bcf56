"""CI regression on reward: the regression study must reproduce the shipped baseline,
``suite/data/regression/baseline.json``.

Refresh the baseline (and read the diff it prints) with
``python -m suite.study regression --update-baseline``.

* Heuristics (RW, lawnmower, SSPG) are deterministic functions of the world, the rewards and the
  seeding: their team objective must match the baseline to 1e-9 nats in every seed × episode.
* Learners (each with both inputs): each seed is deterministic on one machine, but a change
  anywhere in the training path (a new default, a library update, another BLAS) reshuffles the
  randomness. The baseline records 10 seeds; CI's 3-seed mean must reach the one-sided prediction
  bound of ``suite.study.baseline.floor``, whose false-alarm rate across all learners together is
  at most 1% per CI run (checked by simulation below), while a learner that stops learning
  (falling to RW) fails.
* The whole study is deterministic: a cell run again gives the rows it gave in the study (one
  heuristic's and one learner's of each kind of training unit; the study runs once).
"""

import json

import numpy as np
import pandas as pd
import pytest

from suite.study import run_study
from suite.study.baseline import (
    BASELINE,
    CI_SEEDS,
    FALSE_ALARM_RATE,
    baseline_from_rows,
    floor,
)
from suite.study.cells import run_cell
from suite.study.spec import expand, load_spec
from suite.study.table import load_rows

WALL = ["episode_seconds", "train_seconds"]

pytestmark = pytest.mark.slow  # the regression study, run whole (once)


def _run(folder):
    out = run_study(
        "regression", quick=True, workers=2, results_dir=folder, reports_dir=None, progress=False
    )
    return load_rows(out)


@pytest.fixture(scope="module")
def first(tmp_path_factory):
    return _run(tmp_path_factory.mktemp("regression_first"))


@pytest.fixture(scope="module")
def baseline():
    assert BASELINE.is_file(), "run: python -m suite.study regression --update-baseline"
    return json.loads(BASELINE.read_text())


def test_heuristics_reproduce_the_baseline_exactly(first, baseline):
    now = baseline_from_rows(first)
    assert set(now["heuristics"]) == set(baseline["heuristics"])
    for method, values in now["heuristics"].items():
        assert len(values) == CI_SEEDS * 5
        for episode, value in values.items():  # CI's seeds are the baseline's first ones
            assert value == pytest.approx(baseline["heuristics"][method][episode], abs=1e-9), (
                method,
                episode,
            )


def test_learners_reach_their_floor(first, baseline):
    now = baseline_from_rows(first)
    assert set(now["learners"]) == set(baseline["learners"])
    assert len(baseline["learners"]) == 13  # six learners × two inputs, PPO-residual on its own
    rw = sum(baseline["heuristics"]["rw"].values()) / len(baseline["heuristics"]["rw"])
    for key, record in baseline["learners"].items():
        assert record["seeds"] >= 5
        got = now["learners"][key]["mean"]
        assert got >= record["floor"], f"{key}: {got:.3f} < floor {record['floor']:.3f}"
        assert record["mean"] > rw  # the baseline itself is a learner that learned
        assert record["floor"] > rw  # a learner that falls to RW fails


def test_floor_false_alarm_rate_is_at_most_one_percent_across_learners():
    """Simulate CI runs where nothing changed but the randomness: a baseline of m seeds and a new
    run of 3 seeds per learner, all from one normal seed distribution."""
    rng = np.random.default_rng(0)
    runs, learners, m, k = 100_000, 10, 10, CI_SEEDS
    base = rng.normal(50.0, 4.0, size=(runs, learners, m))
    new = rng.normal(50.0, 4.0, size=(runs, learners, k)).mean(axis=2)
    mean, sd = base.mean(axis=2), base.std(axis=2, ddof=1)
    bound = np.vectorize(lambda a, b: floor(a, b, m, k, learners))(mean[:2000], sd[:2000])
    t = (mean - new) / (sd * np.sqrt(1 / k + 1 / m))  # alarm when new < floor
    from scipy import stats as sps

    crit = sps.t.ppf(1 - FALSE_ALARM_RATE / learners, m - 1)
    np.testing.assert_allclose(bound, mean[:2000] - crit * sd[:2000] * np.sqrt(1 / k + 1 / m))
    rate = np.mean((t > crit).any(axis=1))
    assert rate <= FALSE_ALARM_RATE + 3 * np.sqrt(FALSE_ALARM_RATE / runs)
    assert rate > 0.5 * FALSE_ALARM_RATE  # the bound is not needlessly loose
    # the old rule (mean − 2·sd over 3 seeds, sd from 3 seeds) raised far more alarms
    old_sd = base[:, :, :3].std(axis=2, ddof=1)
    old = (new < base[:, :, :3].mean(axis=2) - 2 * old_sd).any(axis=1).mean()
    assert old > 0.15


def test_the_study_is_deterministic(first):
    """A heuristic's cell and a learner's of each training unit (episodes, robot-steps), run
    again in this process: the same rows as in the study's run (which ran them in a worker)."""
    import io

    cells = expand(load_spec("regression"), quick=True)
    picked = {}
    for cell in cells:
        unit = None if not cell.get("train") else next(iter(cell["train"]))
        picked.setdefault((cell["method"] == "sspg" or unit is not None, unit), cell)
    picked = {k: c for k, c in picked.items() if k[0]}
    assert len(picked) == 3, picked.keys()  # sspg, a learner in episodes, one in robot-steps
    for cell in picked.values():
        key, rows, _ = run_cell(cell)
        again = pd.read_csv(io.StringIO(rows.to_csv(index=False)), dtype={"cell": str})
        stored = first[first["cell"] == key].reset_index(drop=True)
        # a column of another method's rows (MF-LSTM-DQN's ``networks``) is empty here
        cols = [
            c for c in stored.columns if c not in WALL and (c in again or stored[c].notna().any())
        ]
        assert len(stored), cell["method"]
        # exact values; dtypes apart (in the study's whole file a learner's train_episodes is a
        # float column, since the heuristics' rows leave it empty)
        pd.testing.assert_frame_equal(
            stored[cols], again[cols], check_dtype=False, check_exact=True, obj=cell["method"]
        )
