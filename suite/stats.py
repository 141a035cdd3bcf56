"""Small, seeded statistics in numpy: bootstrap intervals for means across episodes or seeds."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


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
    boots = []
    for _ in range(n_boot):
        ia = rng.integers(0, a.shape[0], size=a.shape)
        ib = rng.integers(0, b.shape[0], size=b.shape)
        boots.append(prob(np.take_along_axis(a, ia, axis=0), np.take_along_axis(b, ib, axis=0)))
    alpha = (1 - level) / 2
    low, high = np.quantile(boots, [alpha, 1 - alpha])
    return point, float(low), float(high)
