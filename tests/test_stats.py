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


# ------------------------------------------------------------------ honest intervals across seeds
HONEST = ["normal", "gamma(2) (skewness 1.4)", "lognormal(0.5) (skewness 1.75)"]


@pytest.mark.parametrize("seeds", [3, 5, 10])
@pytest.mark.parametrize("distribution", HONEST)
def test_study_interval_covers_at_least_92_percent(seeds, distribution):
    """The interval the studies report (Hall's t) covers the true mean ≥ 92% of the time; the
    percentile bootstrap it replaced does not (so the check can fail)."""
    from suite.stats import coverage

    got = coverage(seeds, distribution, "hall", runs=40000, seed=seeds)
    assert got >= 0.92, f"{distribution}, {seeds} seeds: {got:.4f}"
    assert coverage(seeds, distribution, "bootstrap", runs=4000, seed=seeds) < 0.91


@pytest.mark.parametrize("seeds", [3, 5, 10])
def test_one_sided_miss_rates_of_the_study_interval(seeds):
    """Verdicts confirm on one end of the interval: each end misses at most 7% of the time on the
    skewed scores (about 2.5% on normal ones), the rate quoted in the README."""
    from suite.stats import one_sided_misses

    for distribution in HONEST:
        below, above = one_sided_misses(seeds, distribution, runs=40000, seed=seeds)
        assert below <= 0.07 and above <= 0.07, (distribution, below, above)
    below, above = one_sided_misses(seeds, "normal", runs=40000, seed=seeds)
    assert below == pytest.approx(0.025, abs=0.006) and above == pytest.approx(0.025, abs=0.006)


def test_mean_ci_is_students_t_on_symmetric_data_and_wider_on_the_skewed_side():
    from suite.stats import mean_ci

    x = np.array([1.0, 2.0, 3.0, 4.0, 5.0])  # skewness 0
    mean, lo, hi = mean_ci(x)
    half = sps.t.ppf(0.975, 4) * x.std(ddof=1) / np.sqrt(5)
    assert (mean, lo, hi) == pytest.approx((3.0, 3.0 - half, 3.0 + half))
    skewed = np.array([1.0, 1.1, 1.2, 1.3, 4.0])  # long right tail
    m, lo, hi = mean_ci(skewed)
    assert hi - m > m - lo > 0
    assert np.isnan(mean_ci(np.array([2.0]))[1])
    with pytest.raises(ValueError, match="must not be empty"):
        mean_ci(np.array([]))


def test_diff_ci_is_welchs_interval():
    from suite.stats import diff_ci

    rng = np.random.default_rng(5)
    a, b = rng.normal(3, 1, 6), rng.normal(1, 2, 4)
    d, lo, hi = diff_ci(a, b)
    want = sps.ttest_ind(a, b, equal_var=False).confidence_interval(0.95)
    assert d == pytest.approx(a.mean() - b.mean())
    assert (lo, hi) == pytest.approx((want.low, want.high))


def test_verdict_of_both_ways():
    from suite.stats import verdict_of

    assert verdict_of(1.0, 2.0, 0.0) == "confirmed"
    assert verdict_of(-2.0, -1.0, 0.0) == "refuted"
    assert verdict_of(-1.0, 1.0, 0.0) == "inconclusive"
    assert verdict_of(1.0, 2.0, 2.5, above=False) == "confirmed"
    assert verdict_of(3.0, 4.0, 2.5, above=False) == "refuted"
    assert verdict_of(float("nan"), 1.0, 0.0) == "inconclusive"


def _probability_of_improvement_loop(x, y, n_boot=200, level=0.95, seed=0):
    """The definition, one resample at a time (what ``probability_of_improvement`` computes at
    once with the same draws)."""
    a = np.asarray(x, float).reshape(len(x), -1)
    b = np.asarray(y, float).reshape(len(y), -1)

    def prob(a, b):
        gt = (a[:, None, :] > b[None, :, :]).mean(axis=(0, 1))
        eq = (a[:, None, :] == b[None, :, :]).mean(axis=(0, 1))
        return float(np.mean(gt + 0.5 * eq))

    rng = np.random.default_rng(seed)
    boots = []
    for _ in range(n_boot):
        ia = rng.integers(0, a.shape[0], size=a.shape)
        ib = rng.integers(0, b.shape[0], size=b.shape)
        boots.append(prob(np.take_along_axis(a, ia, axis=0), np.take_along_axis(b, ib, axis=0)))
    low, high = np.quantile(boots, [(1 - level) / 2, 1 - (1 - level) / 2])
    return prob(a, b), float(low), float(high)


def test_probability_of_improvement_is_the_loop_over_resamples_exactly():
    from suite.stats import probability_of_improvement

    rng = np.random.default_rng(3)
    for case in range(60):
        na, nb, tasks = (int(v) for v in rng.integers(1, 6, size=3))
        x = rng.normal(size=(na, tasks)).round(int(rng.integers(0, 3)))  # ties too
        y = rng.normal(size=(nb, tasks)).round(int(rng.integers(0, 3)))
        got = probability_of_improvement(x, y, n_boot=200, seed=case)
        assert got == _probability_of_improvement_loop(x, y, n_boot=200, seed=case)
