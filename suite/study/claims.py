"""Each study's test of the paper's claim: a verdict in words and the table behind it."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd

from suite.plotting import config_from_row, residual_variance
from suite.stats import iqm, probability_of_improvement
from suite.study.figures import _labels, iqm_table, scaling_fit, team_table


def check_claim(study: str, rows: pd.DataFrame) -> tuple[str, pd.DataFrame]:
    """(verdict, table) for a study's rows."""
    checker = {
        "uncertainty": _uncertainty,
        "scaling": _scaling,
        "convergence": _convergence,
        "comparison": _comparison,
        "distribution": _distribution,
    }.get(study.split("_")[0], _objectives)
    return checker(rows)


def _objectives(rows: pd.DataFrame) -> tuple[str, pd.DataFrame]:
    table = iqm_table(team_table(rows), ["label"])
    return "Team objective per method (IQM over seeds, 95% stratified-bootstrap interval).", table


def _uncertainty(rows: pd.DataFrame) -> tuple[str, pd.DataFrame]:
    rows = rows.assign(label=_labels(rows))
    out = []
    for label, team in rows[(rows["episode"] == 0) & (rows["seed"] == 0)].groupby("label"):
        team = team.sort_values("robot")
        config = config_from_row(team.iloc[0])
        var = residual_variance(config, [json.loads(p) for p in team["path"]])
        out.append(
            {
                "panel": label,
                "objective": team["objective"].iloc[0],
                "mean_residual_variance": var.mean(),
            }
        )
    table = pd.DataFrame(out)
    mf = table[table["panel"].str.startswith("mf_lstm_dqn")].reset_index(drop=True)
    sspg = table[table["panel"] == "sspg"]
    if len(mf) >= 2 and len(sspg):
        early, trained = mf.iloc[0], mf.iloc[-1]
        less = trained["mean_residual_variance"] < early["mean_residual_variance"]
        ratio = trained["objective"] / sspg["objective"].iloc[0]
        verdict = (
            f"Trained MF-LSTM-DQN leaves {'less' if less else 'more'} residual uncertainty than early in "
            f"training (mean posterior variance {trained['mean_residual_variance']:.3f} vs "
            f"{early['mean_residual_variance']:.3f}): {'confirmed' if less else 'not confirmed'}. "
            f"Its objective is {ratio:.2f}× SSPG's on these start cells."
        )
    else:
        verdict = "Residual uncertainty per panel."
    return verdict, table


def _scaling(rows: pd.DataFrame) -> tuple[str, pd.DataFrame]:
    slope, intercept, r2 = scaling_fit(rows)
    table = (
        rows.groupby("n_robots")["seconds_per_episode"].agg(["mean", "std", "count"]).reset_index()
    )
    linear = r2 >= 0.95
    verdict = (
        f"Training time per episode is linear in the number of robots: "
        f"{'confirmed' if linear else 'not confirmed'} (least squares {slope * 1e3:.3f} ms/robot + "
        f"{intercept * 1e3:.3f} ms, R² = {r2:.4f}; the test is R² ≥ 0.95)."
    )
    return verdict, table


def _convergence(rows: pd.DataFrame) -> tuple[str, pd.DataFrame]:
    last = rows["episode"].max()
    tenth = max(1, last // 10)
    teams = rows.groupby(["seed", "episode"])["team_return"].first().reset_index()
    final = teams[teams["episode"] > last - tenth]["team_return"].to_numpy()
    before = teams[(teams["episode"] > last - 2 * tenth) & (teams["episode"] <= last - tenth)][
        "team_return"
    ].to_numpy()
    change = (iqm(final) - iqm(before)) / abs(iqm(before))
    per_robot = rows[rows["episode"] > last - tenth].groupby("robot")["robot_return"].mean()
    spread = per_robot.max() / per_robot.min() if per_robot.min() > 0 else np.inf
    plateau = abs(change) < 0.05
    verdict = (
        f"Plateau by episode {last}: {'confirmed' if plateau else 'not confirmed'} (team return IQM "
        f"{iqm(final):.1f} over the last {tenth} episodes vs {iqm(before):.1f} over the {tenth} before, "
        f"{100 * change:+.1f}%; the test is |change| < 5%). Robots' final rewards differ by a factor "
        f"{spread:.2f} (paper: up to 1.5)."
    )
    table = per_robot.rename("final_robot_return").reset_index()
    return verdict, table


def _comparison(rows: pd.DataFrame) -> tuple[str, pd.DataFrame]:
    teams = team_table(rows)
    table = iqm_table(teams, ["label", "budget_pct", "n_robots"])
    bound = teams.groupby(["budget_pct", "n_robots"])["upper_bound"].mean().rename("upper_bound")
    table = table.join(bound, on=["budget_pct", "n_robots"])
    table["optimality_ratio"] = table["objective"] / table["upper_bound"]
    lines, wins, total = [], 0, 0
    for (pct, n), group in teams.groupby(["budget_pct", "n_robots"]):
        mf = group[group["method"] == "mf_lstm_dqn"].groupby("seed")["objective"].mean().to_numpy()
        sspg = group[group["method"] == "sspg"].groupby("seed")["objective"].mean().to_numpy()
        if n <= 3 or len(mf) == 0 or len(sspg) == 0:
            continue
        p, lo, hi = probability_of_improvement(mf, sspg)
        a = table[
            (table["label"] == "mf_lstm_dqn")
            & (table["budget_pct"] == pct)
            & (table["n_robots"] == n)
        ].iloc[0]
        b = table[
            (table["label"] == "sspg") & (table["budget_pct"] == pct) & (table["n_robots"] == n)
        ].iloc[0]
        better = a["ci_low"] > b["ci_high"]
        wins += int(better)
        total += 1
        lines.append(
            f"- budget {pct:g}%, {n} robots: MF-LSTM-DQN {a['objective']:.1f} [{a['ci_low']:.1f}, "
            f"{a['ci_high']:.1f}] vs SSPG {b['objective']:.1f} [{b['ci_low']:.1f}, {b['ci_high']:.1f}]; "
            f"P(MF > SSPG) = {p:.2f} [{lo:.2f}, {hi:.2f}]: {'yes' if better else 'no'}"
        )
    if total:
        verdict = (
            f"MF-LSTM-DQN beats SSPG (intervals apart) in {wins} of {total} settings with more than three "
            f"robots: {'confirmed' if wins == total else 'not confirmed'}.\n" + "\n".join(lines)
        )
    else:
        verdict = "No setting with more than three robots and both MF-LSTM-DQN and SSPG."
    return verdict, table


def _distribution(rows: pd.DataFrame) -> tuple[str, pd.DataFrame]:
    rows = rows.assign(label=_labels(rows))
    out = []
    for label, group in rows.groupby("label"):
        per_robot = group.groupby("robot")["robot_return"].mean()
        out.append(
            {
                "method": label,
                "robot_min": per_robot.min(),
                "robot_max": per_robot.max(),
                "max_over_min": per_robot.max() / per_robot.min()
                if per_robot.min() > 0
                else np.inf,
                "episode_max_over_min": group.groupby(["seed", "episode"])["robot_return"]
                .agg(lambda s: s.max() / s.min() if s.min() > 0 else np.inf)
                .median(),
            }
        )
    table = pd.DataFrame(out)
    get = table.set_index("method")["max_over_min"]
    if "mf_lstm_dqn" in get and "sspg" in get:
        less = get["mf_lstm_dqn"] < get["sspg"]
        verdict = (
            f"Robots' mean rewards vary {get['mf_lstm_dqn']:.2f}× under MF-LSTM-DQN and "
            f"{get['sspg']:.2f}× under SSPG (paper: 2.5× and 6×). MF-LSTM-DQN spreads reward more evenly "
            f"than SSPG: {'confirmed' if less else 'not confirmed'}."
        )
    else:
        verdict = "Spread of reward among robots per method."
    return verdict, table
