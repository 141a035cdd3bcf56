"""Small statistics in numpy/scipy: intervals across seeds whose coverage is checked, and
rliable's aggregates.

Across seeds the studies report the **mean over seeds** (each seed's mean over its episodes) with
``mean_ci``: Hall's (1992) skewness-corrected Student-t interval. With 3–10 seeds a percentile
bootstrap of the seed means is close to their [min, max] and covers the truth ~75% (3 seeds) to
~89% (5 seeds) of the time; the plain t-interval falls to ~91.5% on skewed scores. Hall's interval
covers ≥ 92% at 3, 5 and 10 seeds on normal, gamma(2) and lognormal(σ = 0.5) scores
(``tests/test_stats.py`` measures it; ``coverage_table`` prints the table). Differences between
two methods use ``diff_ci``, Welch's t-interval.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy import stats as _sps

#: what the studies' intervals are, in words (figures, tables and reports use it)
CI_LABEL = "95% Hall t-interval over seeds"


def mean_ci(values: np.ndarray, level: float = 0.95) -> tuple[float, float, float]:
    """(mean, low, high): Hall's skewness-corrected t-interval for the mean of ``values``.

    For T = √n (x̄ − μ) / s and the sample skewness γ, Hall's transformation
    g(T) = T + γT²/(3√n) + γ²T³/(27n) + γ/(6√n) is monotone and nearly pivotal; the interval is
    {μ : t_{α/2} ≤ g(T) ≤ t_{1−α/2}}, t the Student quantiles with n − 1 degrees of freedom.
    With γ = 0 it is Student's t-interval. One value gives (x, nan, nan): no interval.
    """
    x = np.asarray(values, dtype=np.float64).ravel()
    if len(x) == 0:
        raise ValueError("values must not be empty")
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1), got {level!r}")
    lo, hi = _hall(x[None, :], level)
    return float(x.mean()), float(lo[0]), float(hi[0])


def _hall(x: np.ndarray, level: float) -> tuple[np.ndarray, np.ndarray]:
    """Hall's interval for each row of x (runs, n): (low, high)."""
    n = x.shape[1]
    mean = x.mean(axis=1)
    if n < 2:
        nan = np.full(len(x), np.nan)
        return nan, nan
    sd = x.std(axis=1, ddof=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        gamma = np.where(sd > 0, ((x - mean[:, None]) ** 3).mean(axis=1) / sd**3, 0.0)
    u = gamma / (3 * np.sqrt(n))
    c = gamma / (6 * np.sqrt(n))
    q = _sps.t.ppf(0.5 + level / 2, n - 1)

    def inverse(t: float) -> np.ndarray:  # g⁻¹(t) = ((1 + 3u(t − c))^⅓ − 1) / u
        with np.errstate(divide="ignore", invalid="ignore"):
            out = (np.cbrt(1 + 3 * u * (t - c)) - 1) / u
        return np.where(np.abs(u) < 1e-12, t - c, out)

    se = sd / np.sqrt(n)
    return mean - se * inverse(q), mean - se * inverse(-q)


def diff_ci(x: np.ndarray, y: np.ndarray, level: float = 0.95) -> tuple[float, float, float]:
    """(mean(x) − mean(y), low, high): Welch's t-interval (nan bounds if either has < 2 values)."""
    a, b = np.asarray(x, dtype=np.float64).ravel(), np.asarray(y, dtype=np.float64).ravel()
    if len(a) == 0 or len(b) == 0:
        raise ValueError("x and y must not be empty")
    d = float(a.mean() - b.mean())
    if len(a) < 2 or len(b) < 2:
        return d, float("nan"), float("nan")
    va, vb = a.var(ddof=1) / len(a), b.var(ddof=1) / len(b)
    se = np.sqrt(va + vb)
    if se == 0:
        return d, d, d
    df = (va + vb) ** 2 / (va**2 / (len(a) - 1) + vb**2 / (len(b) - 1))
    q = float(_sps.t.ppf(0.5 + level / 2, df))
    return d, float(d - q * se), float(d + q * se)


def verdict_of(low: float, high: float, threshold: float, above: bool = True) -> str:
    """``confirmed`` when the interval lies beyond the threshold on the claimed side, ``refuted``
    when it lies wholly on the other side, ``inconclusive`` when it straddles it (or is undefined).
    """
    if not (np.isfinite(low) and np.isfinite(high)):
        return "inconclusive"
    if above:
        return "confirmed" if low > threshold else "refuted" if high < threshold else "inconclusive"
    return "confirmed" if high < threshold else "refuted" if low > threshold else "inconclusive"


#: the score distributions of the coverage check: (name, draw(rng, shape), true mean)
COVERAGE_DISTRIBUTIONS: dict[str, tuple[Callable[..., np.ndarray], float]] = {
    "normal": (lambda rng, shape: rng.normal(10.0, 2.0, shape), 10.0),
    "gamma(2) (skewness 1.4)": (lambda rng, shape: rng.gamma(2.0, 1.0, shape), 2.0),
    "lognormal(0.5) (skewness 1.75)": (
        lambda rng, shape: rng.lognormal(0.0, 0.5, shape),
        float(np.exp(0.125)),
    ),
    "exponential (skewness 2)": (lambda rng, shape: rng.exponential(1.0, shape), 1.0),
}


def coverage(
    seeds: int, distribution: str, method: str = "hall", runs: int = 20000, seed: int = 0
) -> float:
    """Fraction of ``runs`` simulated studies whose 95% interval over ``seeds`` seed scores covers
    the true mean; ``method`` is ``hall``, ``t`` (Student) or ``bootstrap`` (percentile)."""
    draw, truth = COVERAGE_DISTRIBUTIONS[distribution]
    rng = np.random.default_rng(seed)
    x = draw(rng, (runs, seeds))
    if method == "hall":
        lo, hi = _hall(x, 0.95)
    elif method == "t":
        se = x.std(axis=1, ddof=1) / np.sqrt(seeds)
        q = _sps.t.ppf(0.975, seeds - 1)
        lo, hi = x.mean(axis=1) - q * se, x.mean(axis=1) + q * se
    elif method == "bootstrap":
        draws = rng.integers(0, seeds, size=(runs, 500, seeds))
        boots = np.take_along_axis(x[:, None, :], draws, axis=2).mean(axis=2)
        lo, hi = np.quantile(boots, 0.025, axis=1), np.quantile(boots, 0.975, axis=1)
    else:
        raise ValueError(f"method must be hall, t or bootstrap, got {method!r}")
    return float(np.mean((lo <= truth) & (truth <= hi)))


def one_sided_misses(
    seeds: int, distribution: str, runs: int = 20000, seed: int = 0
) -> tuple[float, float]:
    """(P(truth < low), P(truth > high)) of Hall's 95% interval: a verdict confirms on one end of
    the interval, so its false-confirmation rate is the miss rate on that side (2.5% nominal)."""
    draw, truth = COVERAGE_DISTRIBUTIONS[distribution]
    lo, hi = _hall(draw(np.random.default_rng(seed), (runs, seeds)), 0.95)
    return float(np.mean(truth < lo)), float(np.mean(truth > hi))


def coverage_table(seed_counts: tuple[int, ...] = (3, 5, 10), runs: int = 20000) -> list[dict]:
    """Coverage of the three intervals at each seed count and distribution (for the docs)."""
    return [
        {
            "seeds": n,
            "distribution": name,
            **{
                m: coverage(n, name, m, runs if m != "bootstrap" else runs // 10)
                for m in ("hall", "t", "bootstrap")
            },
        }
        for n in seed_counts
        for name in COVERAGE_DISTRIBUTIONS
    ]


def bootstrap_ci(
    values: np.ndarray,
    statistic: Callable[[np.ndarray], float] = np.mean,
    n_boot: int = 2000,
    level: float = 0.95,
    seed: int = 0,
) -> tuple[float, float, float]:
    """(statistic, low, high): a percentile-bootstrap interval, seeded, over ``values``."""
    values = np.asarray(values, dtype=np.float64)
    if values.ndim != 1 or len(values) == 0:
        raise ValueError(f"values must be a non-empty 1-D array, got shape {values.shape}")
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1), got {level!r}")
    point = float(statistic(values))
    if len(values) == 1:
        return point, point, point
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, len(values), size=(n_boot, len(values)))
    boots = np.array([statistic(values[d]) for d in draws])
    alpha = (1 - level) / 2
    low, high = np.quantile(boots, [alpha, 1 - alpha])
    return point, float(low), float(high)


def iqm(scores: np.ndarray) -> float:
    """Interquartile mean: the mean of the middle 50% of all scores (25% trimmed each side)."""
    x = np.sort(np.asarray(scores, dtype=np.float64).ravel())
    if len(x) == 0:
        raise ValueError("scores must not be empty")
    n = len(x)
    # rliable / scipy.stats.trim_mean(x, 0.25): drop int(0.25 n) from each end
    cut = int(0.25 * n)
    return float(np.mean(x[cut : n - cut]))


def _as_matrix(scores: np.ndarray) -> np.ndarray:
    m = np.asarray(scores, dtype=np.float64)
    if m.ndim == 1:
        m = m[:, None]
    if m.ndim != 2 or m.shape[0] == 0:
        raise ValueError(f"scores must be (runs,) or (runs, tasks), got shape {m.shape}")
    return m


def stratified_bootstrap_ci(
    scores: np.ndarray,
    statistic: Callable[[np.ndarray], float] = iqm,
    n_boot: int = 2000,
    level: float = 0.95,
    seed: int = 0,
) -> tuple[float, float, float]:
    """(statistic, low, high) over a (runs, tasks) score matrix, resampling runs within each task.

    This is rliable's stratified bootstrap (Agarwal et al., 2021): each replicate draws, for every
    task independently, as many runs as it has, with replacement.
    """
    m = _as_matrix(scores)
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1), got {level!r}")
    point = float(statistic(m))
    runs, tasks = m.shape
    if runs == 1:
        return point, point, point
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, runs, size=(n_boot, runs, tasks))
    boots = np.array([statistic(np.take_along_axis(m, d, axis=0)) for d in draws])
    alpha = (1 - level) / 2
    low, high = np.quantile(boots, [alpha, 1 - alpha])
    return point, float(low), float(high)


def probability_of_improvement(
    x: np.ndarray, y: np.ndarray, n_boot: int = 2000, level: float = 0.95, seed: int = 0
) -> tuple[float, float, float]:
    """P(X > Y) (+ ½ P(X = Y)), averaged over tasks, with a stratified-bootstrap interval.

    x (runs_x, tasks) and y (runs_y, tasks) are the scores of two methods on the same tasks; per
    task this is the Mann–Whitney U statistic divided by runs_x · runs_y (rliable's definition).
    """
    a, b = _as_matrix(x), _as_matrix(y)
    if a.shape[1] != b.shape[1]:
        raise ValueError(f"x and y must cover the same tasks, got {a.shape[1]} and {b.shape[1]}")

    def prob(a: np.ndarray, b: np.ndarray) -> float:
        gt = (a[:, None, :] > b[None, :, :]).mean(axis=(0, 1))
        eq = (a[:, None, :] == b[None, :, :]).mean(axis=(0, 1))
        return float(np.mean(gt + 0.5 * eq))

    point = prob(a, b)
    rng = np.random.default_rng(seed)
    ia = np.empty((n_boot, *a.shape), dtype=np.int64)
    ib = np.empty((n_boot, *b.shape), dtype=np.int64)
    for k in range(n_boot):  # the draws in their order, then every resample at once
        ia[k] = rng.integers(0, a.shape[0], size=a.shape)
        ib[k] = rng.integers(0, b.shape[0], size=b.shape)
    tasks = np.arange(a.shape[1])
    ra, rb = a[ia, tasks], b[ib, tasks]  # (n_boot, runs, tasks)
    # counts of wins and ties are exact integers, whatever order they are summed in
    gt = (ra[:, :, None, :] > rb[:, None, :, :]).sum(axis=(1, 2)) / (a.shape[0] * b.shape[0])
    eq = (ra[:, :, None, :] == rb[:, None, :, :]).sum(axis=(1, 2)) / (a.shape[0] * b.shape[0])
    boots = np.mean(gt + 0.5 * eq, axis=1)
    alpha = (1 - level) / 2
    low, high = np.quantile(boots, [alpha, 1 - alpha])
    return point, float(low), float(high)
