"""Statistics: IQM, stratified bootstrap and probability of improvement, against scipy/definitions."""

import numpy as np
import pytest
from scipy import stats as sps

from suite.stats import bootstrap_ci, iqm, probability_of_improvement, stratified_bootstrap_ci


@pytest.mark.parametrize("n", [1, 2, 3, 4, 7, 8, 20, 101])
def test_iqm_is_the_25_percent_trimmed_mean(n):
    x = np.random.default_rng(n).normal(size=n)
    assert iqm(x) == pytest.approx(sps.trim_mean(x, 0.25))


def test_stratified_bootstrap_interval_and_seeding():
    scores = np.random.default_rng(0).normal(10, 2, size=(12, 3))
    point, lo, hi = stratified_bootstrap_ci(scores, seed=1)
    assert lo <= point <= hi and point == pytest.approx(iqm(scores))
    assert stratified_bootstrap_ci(scores, seed=1) == (point, lo, hi)
    assert stratified_bootstrap_ci(scores, seed=2) != (point, lo, hi)
    wide = stratified_bootstrap_ci(scores[:4], seed=1)
    assert wide[2] - wide[1] > hi - lo  # fewer runs, wider interval
    assert stratified_bootstrap_ci(scores[:1]) == (iqm(scores[:1]),) * 3


def test_probability_of_improvement_matches_mann_whitney():
    rng = np.random.default_rng(3)
    x, y = rng.normal(1.0, 1, size=(9, 1)), rng.normal(0.0, 1, size=(7, 1))
    u = sps.mannwhitneyu(x[:, 0], y[:, 0]).statistic
    point, lo, hi = probability_of_improvement(x, y, seed=0)
    assert point == pytest.approx(u / (9 * 7))
    assert lo <= point <= hi
    assert probability_of_improvement(x, x)[0] == pytest.approx(0.5)
    with pytest.raises(ValueError, match="same tasks"):
        probability_of_improvement(x, np.zeros((3, 2)))


def test_mean_bootstrap():
    x = np.arange(10.0)
    point, lo, hi = bootstrap_ci(x)
    assert point == 4.5 and lo < 4.5 < hi
    with pytest.raises(ValueError, match="non-empty"):
        bootstrap_ci(np.array([]))
