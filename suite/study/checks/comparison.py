"""The `comparison` check: Fig. 5: the team objective against the number of robots, every method, with the bound.

Its claims (``claims``: rows → records of ``claims.json``) and its figures (``figures``: rows →
named figures), registered as check ``comparison`` (``suite.study.checks``).
"""

from __future__ import annotations

from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from suite.aggregate import (  # noqa: E402
    off_grid_share,
    seed_table,
    team_table,
)
from suite.labels import (  # noqa: E402
    beyond_paper_methods,
    input_modes,
    label_order,
    learns,
    style_of,
)
from suite.stats import (  # noqa: E402
    CI_LABEL,
    iqm,
    probability_of_improvement,
    stratified_bootstrap_ci,
    verdict_of,
)
from suite.study.checks.certified import (  # noqa: E402
    ROLLOUT_TARGET,
    bound_table,
    bound_tables,
    over_best,
    share_claims,
    split,
)
from suite.study.checks.registry import Check, register_check  # noqa: E402
from suite.study.claims import (  # noqa: E402
    learner_modes,
    outperforms,
    record,
)
from suite.study.figures import (  # noqa: E402
    BASELINE,
    BOOT_LABEL,
    Drawn,
    scenario_order,
)
from suite.style import line_kwargs, point_kwargs  # noqa: E402

# ------------------------------------------------------------------------------ claims


def _slope_ci(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    from scipy import stats as sps

    fit = sps.linregress(x, y)
    dof = len(x) - 2
    if dof < 1 or not np.isfinite(fit.stderr):
        return float(fit.slope), float("nan"), float("nan")
    half = float(sps.t.ppf(0.975, dof)) * fit.stderr
    return float(fit.slope), float(fit.slope - half), float(fit.slope + half)


def at_budget(rows: pd.DataFrame) -> tuple[pd.DataFrame, dict[int, pd.DataFrame]]:
    """The rows of the full training budget (every learner's last stage, and the heuristics'),
    and, per earlier checkpoint in robot-steps, the learners' rows there with the heuristics'."""
    if "train_timesteps" not in rows or "cell" not in rows or rows["train_timesteps"].isna().all():
        return rows, {}
    steps = rows["train_timesteps"]
    last = steps.isna() | (steps == rows.groupby("cell")["train_timesteps"].transform("max"))
    heuristics = rows[steps.isna()]
    earlier = {
        int(point): pd.concat([heuristics, group], ignore_index=True)
        for point, group in rows[~last].groupby("train_timesteps")
    }
    return rows[last].reset_index(drop=True), earlier


def claims(rows: pd.DataFrame) -> list[dict[str, Any]]:
    rows, certified = split(rows)
    rows, earlier = at_budget(rows)
    out = _claims(rows)
    # beyond the paper: how near the rollout comes to the best certified bound
    out += share_claims(over_best(rows, certified), "rollout", ROLLOUT_TARGET)
    for point, stage in earlier.items():  # the paper's claim at each checkpoint of the same runs
        teams = team_table(stage)
        for mode in learner_modes(stage):
            for found in outperforms(teams, "mf_lstm_dqn", mode, "sspg", more_than=3):
                found["claim"] = f"{found['claim']} (after {point:,} robot-steps of training)"
                found["detail"]["train_timesteps"] = point
                out.append(found)
    return out


def _claims(rows: pd.DataFrame) -> list[dict[str, Any]]:
    teams = team_table(rows)
    out: list[dict[str, Any]] = []
    for mode in learner_modes(rows):
        for baseline in ("rw", "sspg"):
            out += outperforms(teams, "mf_lstm_dqn", mode, baseline, more_than=3)
    # our extensions against the paper's strongest baseline, at every robot count
    for method in beyond_paper_methods():
        present = teams[teams["method"] == method]
        modes: list[str | None] = list(input_modes(present)) if learns(method) else [None]
        for own in modes if not present.empty else []:
            out += outperforms(teams, method, own, "sspg", more_than=0)
    # "a larger number of robots leads to a larger reward for all algorithms", per scenario
    for scenario, group in teams.groupby("scenario"):
        for lab in label_order(group["label"]):
            sub = group[group["label"] == lab]
            per_seed = sub.groupby(["n_robots", "seed"])["objective"].mean().reset_index()
            if per_seed["n_robots"].nunique() < 2 or len(per_seed) < 3:
                continue
            slope, lo, hi = _slope_ci(
                per_seed["n_robots"].to_numpy(float), per_seed["objective"].to_numpy(float)
            )
            out.append(
                record(
                    f"More robots give {lab} more team reward ({scenario})",
                    "least-squares slope of the seed-level team objective on the number of robots "
                    "(nats per robot)",
                    slope,
                    0.0,
                    verdict_of(lo, hi, 0.0),
                    scenario=scenario,
                    input=sub["obs_mode"].dropna().iloc[0]
                    if sub["obs_mode"].notna().any()
                    else None,
                    ci_low=lo,
                    ci_high=hi,
                    interval="95% t-interval of the OLS slope",
                    robots=sorted(int(n) for n in per_seed["n_robots"].unique()),
                )
            )
    return out


# ----------------------------------------------------------------------------- figures


def figures(rows: pd.DataFrame) -> Drawn:
    rows, certified = split(rows)
    teams = team_table(at_budget(rows)[0])
    drawn = [(_objective_against_robots(teams, bound_table(certified)), "comparison")]
    if BASELINE in set(teams["label"]):
        drawn += [
            (_interval_figure(teams), "comparison_intervals"),
            (_poi_figure(teams), "comparison_poi"),
        ]
    return drawn


def _objective_against_robots(teams: pd.DataFrame, strips: pd.DataFrame) -> plt.Figure:
    table = seed_table(teams, ["label", "scenario", "n_robots"])
    bounds = teams.groupby(["scenario", "n_robots"])["upper_bound"].mean().reset_index()
    scenarios = scenario_order(teams)
    fig, axes = plt.subplots(1, len(scenarios), figsize=(5.2 * len(scenarios) + 2.6, 4.6))
    axes = np.atleast_1d(axes)
    order = label_order(table["label"])
    for ax, scenario in zip(axes, scenarios):
        sub = table[table["scenario"] == scenario]
        for label in order:
            group = sub[sub["label"] == label].sort_values("n_robots")
            if group.empty:
                continue
            style = style_of(label)
            ax.plot(
                group["n_robots"],
                group["objective"],
                label=label,
                lw=1.5,
                ms=6,
                **line_kwargs(style),
            )
            ax.fill_between(
                group["n_robots"], group["ci_low"], group["ci_high"], color=style.color, alpha=0.12
            )
        b = bounds[bounds["scenario"] == scenario].sort_values("n_robots")
        ax.plot(
            b["n_robots"],
            b["upper_bound"],
            color="0.35",
            ls=(0, (6, 3)),
            lw=1.2,
            label="block bound (certified)",
        )
        mine = strips[strips["scenario"] == scenario] if len(strips) else pd.DataFrame()
        if len(mine):
            mine = mine.sort_values("robots")
            ax.plot(
                mine["robots"],
                mine["best_bound"],
                color="0.15",
                ls=(0, (1.5, 1.5)),
                lw=1.4,
                label="best certified bound",
            )
        ax.set_title(scenario)
        ax.set_xticks(sorted(sub["n_robots"].unique()))
        ax.set_xlabel("robots")
        ax.set_ylabel("team objective (nats)")
    axes[-1].legend(fontsize=8, loc="center left", bbox_to_anchor=(1.02, 0.5))
    fig.suptitle(
        f"Team objective against the number of robots (cf. Fig. 5): mean over "
        f"{int(table['seeds'].max())} seeds, bands: {CI_LABEL}",
        fontsize=11,
    )
    fig.tight_layout()
    return fig


def seed_matrix(teams: pd.DataFrame, label: str, scenario: str) -> pd.DataFrame:
    """(seeds, robot counts): each seed's mean team objective of ``label`` in ``scenario``; seeds
    missing a robot count are dropped (the stratified bootstrap needs a full matrix)."""
    sub = teams[(teams["label"] == label) & (teams["scenario"] == scenario)]
    return sub.pivot_table(index="seed", columns="n_robots", values="objective").dropna()


def normalised_scores(teams: pd.DataFrame, label: str, scenario: str) -> np.ndarray:
    """``seed_matrix`` divided, robot count by robot count, by SSPG's mean over seeds there."""
    scores = seed_matrix(teams, label, scenario)
    base = seed_matrix(teams, BASELINE, scenario).mean(axis=0)
    common = [n for n in scores.columns if n in base.index]
    return (scores[common] / base[common]).to_numpy()


def interval_table(teams: pd.DataFrame) -> pd.DataFrame:
    """Per scenario × label × aggregate (IQM, mean): the normalised score with ``BOOT_LABEL``."""
    out = []
    for scenario in scenario_order(teams):
        for label in label_order(teams["label"]):
            scores = normalised_scores(teams, label, scenario)
            if scores.size == 0:
                continue
            for name, stat in (("IQM", iqm), ("mean", lambda m: float(np.mean(m)))):
                point, low, high = stratified_bootstrap_ci(scores, stat)
                out.append(
                    dict(
                        scenario=scenario,
                        label=label,
                        aggregate=name,
                        value=point,
                        low=low,
                        high=high,
                        seeds=scores.shape[0],
                        robot_counts=scores.shape[1],
                    )
                )
    return pd.DataFrame(out)


def poi_table(teams: pd.DataFrame) -> pd.DataFrame:
    """Per scenario × label (other than SSPG) × robots ("all": averaged over robot counts):
    P(a seed of the label beats a seed of SSPG) with its 95% bootstrap interval."""
    out = []
    for scenario in scenario_order(teams):
        base = seed_matrix(teams, BASELINE, scenario)
        for label in label_order(teams["label"]):
            if label == BASELINE:
                continue
            x = seed_matrix(teams, label, scenario)
            common = [n for n in x.columns if n in base.columns]
            if not common or x.empty:
                continue
            keys: list[tuple[str | int, list]] = [("all", common)] + [(int(n), [n]) for n in common]
            for robots, cols in keys:
                p, low, high = probability_of_improvement(x[cols].to_numpy(), base[cols].to_numpy())
                out.append(
                    dict(scenario=scenario, label=label, robots=robots, poi=p, low=low, high=high)
                )
    return pd.DataFrame(out)


def _interval_rows(ax: plt.Axes, order: list[str], table: pd.DataFrame, x: str) -> None:
    """rliable's interval plot: one row per label, a bar over the interval, a tick at the point."""
    for y, label in enumerate(order):
        row = table[table["label"] == label]
        if row.empty:
            continue
        r = row.iloc[0]
        style = style_of(label)
        ax.barh(
            y,
            r["high"] - r["low"],
            left=r["low"],
            height=0.6,
            color=style.color,
            alpha=0.35,
            edgecolor=style.color,
        )
        ax.plot([r[x]], [y], ms=8, **point_kwargs(style))
    ax.set_yticks(range(len(order)))
    ax.set_ylim(len(order) - 0.5, -0.5)


def _interval_figure(teams: pd.DataFrame) -> plt.Figure:
    table = interval_table(teams)
    scenarios = list(dict.fromkeys(table["scenario"]))
    order = label_order(table["label"])
    fig, axes = plt.subplots(
        len(scenarios),
        2,
        figsize=(10.5, 0.42 * len(order) * len(scenarios) + 1.6),
        squeeze=False,
        sharey=True,
    )
    for row, scenario in zip(axes, scenarios):
        for ax, name in zip(row, ("IQM", "mean")):
            sub = table[(table["scenario"] == scenario) & (table["aggregate"] == name)]
            _interval_rows(ax, order, sub, "value")
            ax.axvline(1.0, color="0.3", ls="--", lw=1.0)
            ax.set_yticklabels(order, fontsize=8)
            ax.set_title(f"{scenario}: {name}", fontsize=10)
            ax.set_xlabel(f"team objective / {BASELINE}'s mean (same robots)", fontsize=9)
    seeds, counts = int(table["seeds"].max()), int(table["robot_counts"].max())
    fig.suptitle(
        f"Normalised team objective (1 = {BASELINE}; dashed), {seeds} seeds × {counts} robot "
        f"counts pooled per method\nbars: {BOOT_LABEL}; few seeds make them narrow",
        fontsize=10,
    )
    fig.tight_layout()
    return fig


def _poi_figure(teams: pd.DataFrame) -> plt.Figure:
    table = poi_table(teams)
    scenarios = list(dict.fromkeys(table["scenario"]))
    order = label_order(table["label"])
    fig, axes = plt.subplots(
        2,
        len(scenarios),
        figsize=(5.4 * len(scenarios) + 2.6, 0.45 * len(order) + 5.6),
        squeeze=False,
        gridspec_kw={"height_ratios": [0.45 * len(order) + 0.6, 3.6]},
    )
    for top, bottom, scenario in zip(axes[0], axes[1], scenarios):
        sub = table[table["scenario"] == scenario]
        _interval_rows(top, order, sub[sub["robots"] == "all"], "poi")
        top.set_yticklabels(order, fontsize=8)
        top.set_title(f"{scenario}: all robot counts", fontsize=10)
        each = sub[sub["robots"] != "all"].astype({"robots": int})
        counts = sorted(each["robots"].unique())
        step = 0.6 * min(np.diff(counts)) / max(len(order), 1) if len(counts) > 1 else 0.1
        for k, label in enumerate(order):
            line = each[each["label"] == label].sort_values("robots")
            if line.empty:
                continue
            shift = (k - (len(order) - 1) / 2) * step  # side by side, so the bars do not overlap
            bottom.errorbar(
                line["robots"] + shift,
                line["poi"],
                yerr=[line["poi"] - line["low"], line["high"] - line["poi"]],
                capsize=2,
                lw=1.2,
                ms=5,
                elinewidth=0.9,
                label=label,
                **line_kwargs(style_of(label)),
            )
        bottom.set_xticks(counts)
        bottom.set_ylim(-0.04, 1.04)
        bottom.set_xlabel("robots")
        bottom.set_ylabel(f"P(method > {BASELINE})", fontsize=9)
        bottom.set_title(f"{scenario}: each robot count", fontsize=10)
        top.axvline(0.5, color="0.3", ls="--", lw=1.0)
        bottom.axhline(0.5, color="0.3", ls="--", lw=1.0)
        if top is not axes[0][0]:  # the methods are named once, on the left
            top.tick_params(labelleft=False)
        top.set_xlim(-0.03, 1.03)
        top.set_xlabel(f"P(method > {BASELINE})", fontsize=9)
    handles = axes[1][-1].get_legend_handles_labels()[0] + [
        Line2D([], [], color="0.3", ls="--", lw=1.0, label="0.5: as likely better as worse")
    ]
    axes[1][-1].legend(handles=handles, fontsize=7, loc="center left", bbox_to_anchor=(1.02, 0.5))
    fig.suptitle(
        f"Probability of improvement over {BASELINE}: the chance that a seed of the method gets a "
        f"higher team objective than a seed of {BASELINE}\nwith as many robots (top: averaged "
        "over robot counts); bars: 95% bootstrap interval over seeds (few seeds make it narrow)",
        fontsize=10,
    )
    fig.tight_layout()
    return fig


def tables(rows: pd.DataFrame) -> list[tuple[str, pd.DataFrame]]:
    """The share of every method's robot-steps spent on moves off the grid (0 where each acts
    among admissible moves only), at each training budget; with certified bounds, each method's
    objective over the best of them and the bounds themselves."""
    rows, certified = split(rows)
    by = [c for c in ("method", "obs_mode", "train_timesteps") if c in rows]
    share = off_grid_share(rows, by=by)
    share["off_grid"] = (100 * share["off_grid"]).round(2)
    out = [("Robot-steps on moves off the grid (%), every evaluation episode", share)]
    return out + bound_tables(at_budget(rows)[0], certified)


CHECK = register_check(
    Check(
        name="comparison",
        kinds=("evaluate",),
        claims=claims,
        figures=figures,
        tables=tables,
    )
)
