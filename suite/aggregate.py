"""The tables and statistics behind figures, claims and benchmarks: one module for all three.

The team and per-seed tables (mean over seeds of each
seed's mean, with ``suite.stats.mean_ci``), the plateau of a training curve, the within-episode
spread among robots, line and quadratic fits (the scaling sweep), and the residual variance map of
a set of paths. ``suite.study.figures`` draws them, ``suite.study.claims`` judges them and
``suite.bench`` reports them; none of them draws or writes anything here.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from suite.env import EnvConfig, prior_of
from suite.gp import InformationState
from suite.labels import labels, learns
from suite.stats import mean_ci


def scenario_of(row: pd.Series) -> str:
    """ "team budget 40%" (``budget_pct``: the team's total moves fixed) or "20 moves per robot"."""
    pct = row.get("budget_pct")
    if pct is not None and not pd.isna(pct):
        return f"team budget {float(pct):g}%"
    moves = int(row["budget_moves"])
    return f"{moves} move{'s' if moves != 1 else ''} per robot"


def scenarios(rows: pd.DataFrame) -> pd.Series:
    """``scenario_of`` for every row, formatted once per budget value."""
    pct, moves = rows["budget_pct"], rows["budget_moves"]
    team = pct.map({v: f"team budget {float(v):g}%" for v in pct.dropna().unique()})
    per_robot = moves.map(
        {v: f"{int(v)} move{'s' if v != 1 else ''} per robot" for v in moves.dropna().unique()}
    )
    return team.where(pct.notna(), per_robot)


def team_table(rows: pd.DataFrame, worlds: tuple[str, ...] = ()) -> pd.DataFrame:
    """One row per method × input × robots × budget × seed × episode (× training length), and
    per value of the ``worlds`` columns (a study that varies the world: lengthscale, grid)."""
    rows = rows.assign(label=labels(rows), scenario=scenarios(rows))
    keys = ["method", "label", "obs_mode", "scenario", "n_robots", "budget_moves", *worlds]
    keys += ["variant"] if "variant" in rows else []
    keys += ["seed"]
    keys += ["episode"] + (["train_episodes"] if "train_episodes" in rows else [])
    agg = {"objective": ("objective", "first"), "team_return": ("team_return", "first")}
    if "upper_bound" in rows:
        agg["upper_bound"] = ("upper_bound", "first")
    teams = rows.groupby(keys, dropna=False).agg(**agg).reset_index()
    teams.loc[~teams["method"].map(learns), "obs_mode"] = None  # a heuristic has no input
    return teams


def seed_table(teams: pd.DataFrame, by: list[str], value: str = "objective") -> pd.DataFrame:
    """Mean over seeds of each seed's mean ``value``, with the 95% Hall t-interval."""
    out = []
    for key, group in teams.groupby(by, dropna=False, sort=True):
        per_seed = group.groupby("seed")[value].mean().to_numpy()
        point, low, high = mean_ci(per_seed)
        entry = dict(zip(by, key if isinstance(key, tuple) else (key,)))
        entry.update({value: point, "ci_low": low, "ci_high": high, "seeds": len(per_seed)})
        out.append(entry)
    return pd.DataFrame(out)


def quadratic_share(x: np.ndarray, y: np.ndarray) -> dict[str, float]:
    """Least squares y = a + b·x + c·x² and the share of the fitted rise from min(x) to max(x)
    that the quadratic term makes, q = c(x₁² − x₀²) / (ŷ(x₁) − ŷ(x₀)), with its t-interval
    (delta method, n − 3 degrees of freedom). A line gives q ≈ 0, a parabola through 0 gives 1."""
    from scipy import stats as sps

    x, y = np.asarray(x, float), np.asarray(y, float)
    out = line_fit(x, y)
    design = np.stack([np.ones_like(x), x, x**2], axis=1)
    dof = len(x) - 3
    if dof < 1 or np.linalg.matrix_rank(design) < 3:
        return out | {"q": float("nan"), "q_low": float("nan"), "q_high": float("nan"), "dof": dof}
    beta, *_ = np.linalg.lstsq(design, y, rcond=None)
    resid = y - design @ beta
    cov = (resid @ resid / dof) * np.linalg.inv(design.T @ design)
    d1, d2 = x.max() - x.min(), x.max() ** 2 - x.min() ** 2
    b, c = beta[1], beta[2]
    rise = b * d1 + c * d2
    q = c * d2 / rise
    grad = np.array([0.0, -c * d2 * d1 / rise**2, d2 * b * d1 / rise**2])
    se = float(np.sqrt(max(grad @ cov @ grad, 0.0)))
    half = float(sps.t.ppf(0.975, dof)) * se
    return out | {"q": float(q), "q_low": float(q - half), "q_high": float(q + half), "dof": dof}


def smoothing_window(episodes: int) -> int:
    """The rolling window of the convergence curves and of the plateau test."""
    return max(5, int(episodes // 30))


def plateau_band(team_returns: np.ndarray, window: int, tolerance: float = 0.05) -> float:
    """Half-width of the plateau band: ``tolerance`` of the final level, widened to four standard
    errors of a ``window``-episode mean where episodes are noisier than that (so noise alone does
    not push the plateau late)."""
    x = np.asarray(team_returns, float)
    tail = x[len(x) - max(1, len(x) // 10) :]
    noise = 4 * tail.std(ddof=1) / np.sqrt(window) if len(tail) > 1 else 0.0
    return float(max(tolerance * abs(tail.mean()), noise))


def plateau_episode(team_returns: np.ndarray, window: int, tolerance: float = 0.05) -> int:
    """The first episode (1-based) after which the ``window``-episode rolling mean of the team
    return stays within the plateau band (``plateau_band``) of its final level, the mean of the
    last 10% of episodes."""
    x = np.asarray(team_returns, float)
    n = len(x)
    final = x[n - max(1, n // 10) :].mean()
    smooth = pd.Series(x).rolling(window, min_periods=1).mean().to_numpy()
    outside = np.abs(smooth - final) > plateau_band(x, window, tolerance)
    if not outside.any():
        return 1
    return int(np.nonzero(outside)[0][-1] + 2)


def within_episode_ratio(rows: pd.DataFrame) -> pd.DataFrame:
    """Per label × seed × episode: max/min of the robots' rewards (inf when min ≤ 0)."""
    if "label" not in rows:
        rows = rows.assign(label=labels(rows))

    def ratio(s: pd.Series) -> float:
        return float(s.max() / s.min()) if s.min() > 0 else float("inf")

    return (
        rows.groupby(["label", "method", "obs_mode", "seed", "episode"], dropna=False)[
            "robot_return"
        ]
        .agg(ratio)
        .rename("max_over_min")
        .reset_index()
    )


def line_fit(x: np.ndarray, y: np.ndarray) -> dict[str, float]:
    """Least-squares line y = intercept + slope·x and its R² (1 when y is constant)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    slope, intercept = np.polyfit(x, y, 1)
    total = np.sum((y - y.mean()) ** 2)
    residual = np.sum((y - (slope * x + intercept)) ** 2)
    return {
        "slope": float(slope),
        "intercept": float(intercept),
        "r2": float(1.0 - residual / total) if total > 0 else 1.0,
    }


def residual_variance(config: EnvConfig, paths: Sequence[Sequence[Sequence[int]]]) -> np.ndarray:
    """Posterior variance map (height, width) after visiting every cell of ``paths``."""
    prior = prior_of(config)
    cells = [int(r) * config.width + int(c) for path in paths for r, c in path]
    state = InformationState(prior, "eq4", capacity=len(set(cells)))
    state.reset(dict.fromkeys(cells))
    return state.posterior_variance().reshape(config.height, config.width).copy()


def steps_in_place(path: Sequence[Sequence[int]]) -> int:
    """How many moves of one robot's path (its cells, start first) left it where it was: the
    moves off the grid (every admissible move changes the cell)."""
    return sum(1 for a, b in zip(path[:-1], path[1:]) if tuple(a) == tuple(b))


def off_grid_share(rows: pd.DataFrame, by: Sequence[str] = ("method", "obs_mode")) -> pd.DataFrame:
    """The share of robot-steps spent on moves off the grid, per group of ``by``, from the rows'
    ``path`` column (JSON, one robot's cells per row): columns ``steps`` and ``off_grid``."""
    import json

    paths = rows["path"].map(json.loads)
    moves = paths.map(len) - 1
    stayed = paths.map(steps_in_place)
    keys = [rows[k].fillna("") if k in rows else pd.Series("", index=rows.index) for k in by]
    frame = pd.DataFrame({"steps": moves, "stayed": stayed})
    grouped = frame.groupby([k.rename(n) for k, n in zip(keys, by)], sort=True).sum()
    grouped["off_grid"] = grouped["stayed"] / grouped["steps"]
    return grouped[["steps", "off_grid"]].reset_index()
