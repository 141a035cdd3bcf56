"""The figures of each study (seaborn, PNG and PDF), and the tables behind them.

Across seeds every figure shows the mean over seeds (each seed's mean over its episodes) with
``suite.stats.mean_ci`` (Hall's skewness-corrected t-interval, 95%, coverage checked by simulation
in ``tests/test_stats.py``). Learners are labelled with the input they had: "MF-LSTM-DQN (paper
input)" (own cell, budget left, mean action) or "MF-LSTM-DQN (with uncertainty patches)" (also the
local posterior-uncertainty and visited patches, our extension). Every label is drawn in the same
style (colour, marker, line style) in every figure: ``suite.style.style_of``.

The comparison adds two rliable-style figures (Agarwal et al., 2021): the interquartile mean and
the mean of each method's team objective divided by SSPG's mean in the same setting, with 95%
stratified-bootstrap intervals (seeds resampled within each robot count), and the probability that
a method's seed beats an SSPG seed in the same setting, with its 95% bootstrap interval.
"""

from __future__ import annotations

import json
import textwrap
from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import seaborn as sns  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.ticker import NullFormatter  # noqa: E402

from suite.aggregate import (  # noqa: E402
    INPUT_ORDER,
    INPUTS,
    input_modes,
    label_of,
    label_order,
    labels,
    plateau_episode,
    quadratic_share,
    seed_table,
    smoothing_window,
    team_table,
    within_episode_ratio,
)
from suite.plotting import add_path_legend, plot_residual_uncertainty  # noqa: E402
from suite.schema import config_from_row  # noqa: E402
from suite.stats import (  # noqa: E402
    CI_LABEL,
    iqm,
    mean_ci,
    probability_of_improvement,
    stratified_bootstrap_ci,
)
from suite.style import DPI, style_of  # noqa: E402

sns.set_theme(style="whitegrid", context="notebook")

#: what the comparison's rliable figures normalise by and compare against
BASELINE = "SSPG"
#: the paper's plateau of the training curves (Fig. 4)
PAPER_PLATEAU = 1500
BOOT_LABEL = "95% stratified-bootstrap interval (seeds resampled within each robot count)"

Drawn = list[tuple[plt.Figure, str]]


def make_figures(check: str, rows: pd.DataFrame, out: Path) -> list[Path]:
    """Draw the figures of a study's ``check`` into ``out``, each as PNG (``suite.style.DPI``) and
    PDF; returns the PNG paths (the comparison writes three figures, the other checks one)."""
    if rows.empty:
        return []
    drawer: Callable[[pd.DataFrame], Drawn] = {
        "uncertainty": _uncertainty,
        "scaling": _scaling,
        "convergence": _convergence,
        "comparison": _comparison,
        "distribution": _distribution,
        "objectives": _objective_bars,
        "sensitivity": _sensitivity,
        "ablation": _ablation,
        "transfer": _transfer,
    }[check]
    out.mkdir(parents=True, exist_ok=True)
    pngs = []
    for fig, name in drawer(rows):
        png = out / f"{name}.png"
        # "tight": legends placed beside the axes are kept, not cut at the figure's edge
        fig.savefig(png, dpi=DPI, bbox_inches="tight", pad_inches=0.1)
        fig.savefig(out / f"{name}.pdf", bbox_inches="tight", pad_inches=0.1)
        pngs.append(png)
    plt.close("all")
    return pngs


def _uncertainty(rows: pd.DataFrame) -> Drawn:
    rows = rows.assign(label=labels(rows))
    first = rows[(rows["episode"] == 0) & (rows["seed"] == 0)]
    panels: list[str] = []
    for mode in INPUT_ORDER:  # each learner input: early, then trained
        mf = first[(first["method"] == "mf_lstm_dqn") & (first["obs_mode"] == mode)]
        panels += list(dict.fromkeys(mf.sort_values("train_episodes")["label"]))
    panels += [lab for lab in label_order(first["label"]) if lab not in panels]
    cols = 3 if len(panels) > 4 else len(panels)
    nrows = int(np.ceil(len(panels) / cols))
    fig, axes = plt.subplots(nrows, cols, figsize=(4.4 * cols, 4.3 * nrows + 0.5), squeeze=False)
    for ax, label in zip(axes.flat, panels):
        team = first[first["label"] == label].sort_values("robot")
        config = config_from_row(team.iloc[0])
        paths = [json.loads(p) for p in team["path"]]
        title = (
            f"{label.replace(' (', chr(10) + '(')}\nobjective {team['objective'].iloc[0]:.1f} nats"
        )
        plot_residual_uncertainty(config, paths, ax=ax, title=title, colorbar=True)
        ax.title.set_fontsize(9)
    for ax in list(axes.flat)[len(panels) :]:
        ax.set_visible(False)
    starts = str(first["starts"].iloc[0]) if "starts" in first else ""
    colour_note = (
        "a robot keeps its colour across panels (fixed starts)"
        if starts == "fixed"
        else "colours only tell paths apart"
    )
    add_path_legend(fig, f"each robot's path; {colour_note}")
    fig.suptitle(
        "Residual uncertainty at the end of an episode, seed 0 (cf. the paper's Fig. 2)",
        fontsize=11,
    )
    fig.tight_layout(rect=(0, 0.5 / (4.3 * nrows + 0.5) + 0.02, 1, 1))
    return [(fig, "uncertainty")]


def _scaling(rows: pd.DataFrame) -> Drawn:
    fig, ax = plt.subplots(figsize=(6.6, 5.4))
    rows = rows.assign(ms=rows["seconds_per_episode"].astype(float) * 1e3)
    modes = input_modes(rows)
    table = seed_table(rows, ["obs_mode", "n_robots"], value="ms")
    width = 0.08 * (rows["n_robots"].max() - rows["n_robots"].min() + 1) / 4
    for i, mode in enumerate(modes):
        label = label_of("mf_lstm_dqn", mode)
        style = style_of(label)
        sub = rows[rows["obs_mode"] == mode]
        shift = (i - (len(modes) - 1) / 2) * width  # side by side, so the bars do not overlap
        x, y = sub["n_robots"].to_numpy(float), sub["ms"].to_numpy(float)
        ax.scatter(x + 2.2 * shift, y, color=style.color, marker="o", s=10, alpha=0.5, lw=0)
        means = table[table["obs_mode"] == mode].sort_values("n_robots")
        ax.errorbar(
            means["n_robots"] + shift,
            means["ms"],
            yerr=[means["ms"] - means["ci_low"], means["ci_high"] - means["ms"]],
            capsize=3,
            lw=0,
            elinewidth=1.2,
            ms=6,
            label=f"{label}: mean over seeds",
            **(style.point()),
        )
        fit = quadratic_share(x, y)
        xs = np.linspace(x.min(), x.max(), 50)
        ax.plot(
            xs,
            fit["slope"] * xs + fit["intercept"],
            color=style.color,
            ls=style.linestyle,
            lw=1.2,
            label=f"fitted line {fit['slope']:.2f} ms/robot; quadratic share {fit['q']:.2f} "
            f"[{fit['q_low']:.2f}, {fit['q_high']:.2f}]",
        )
    ax.set_xticks(sorted(rows["n_robots"].unique()))
    ax.set_xlabel("robots")
    ax.set_ylabel("training time per episode (ms)")
    ax.set_title(
        f"MF-LSTM-DQN training time per episode (cf. Fig. 3): mean of {rows['seed'].nunique()} "
        f"seeds,\n{CI_LABEL} (small dots: single seeds; fits over all seeds)",
        fontsize=9,
    )
    handles, names = ax.get_legend_handles_labels()
    ranked = sorted(zip(handles, names), key=lambda h: (not h[1].startswith("MF"), 0))
    pairs = [p for pair in zip(ranked[: len(modes)], ranked[len(modes) :]) for p in pair]
    ax.legend(*zip(*pairs), fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=1)
    fig.tight_layout()
    return [(fig, "scaling")]


def _convergence(rows: pd.DataFrame) -> Drawn:
    modes = input_modes(rows)
    last = int(rows["episode"].max())
    window = smoothing_window(last)
    reaches_paper = PAPER_PLATEAU <= 1.1 * last  # a short run is not stretched out to it
    paper_label = f"paper: plateau at ~{PAPER_PLATEAU:,}"
    fig, axes = plt.subplots(
        1, len(modes), figsize=(6.4 * len(modes), 4.3), squeeze=False, sharey=True
    )
    for ax, mode in zip(axes[0], modes):
        sub = rows[rows["obs_mode"] == mode]
        per_robot = sub.groupby(["episode", "robot"])["robot_return"].mean().reset_index()
        per_robot["smoothed"] = per_robot.groupby("robot")["robot_return"].transform(
            lambda s: s.rolling(window, min_periods=1).mean()
        )
        sns.lineplot(
            data=per_robot,
            x="episode",
            y="smoothed",
            hue="robot",
            style="robot",
            palette="colorblind",
            ax=ax,
            lw=1.2,
        )
        teams = sub.groupby(["seed", "episode"])["team_return"].first()
        plateaus = [plateau_episode(s.to_numpy(), window) for _, s in teams.groupby("seed")]
        ax.axvline(float(np.mean(plateaus)), color="k", ls=":", lw=1.2, label="plateau (mean)")
        if reaches_paper:
            ax.axvline(PAPER_PLATEAU, color="0.5", ls="--", lw=1.0, label=paper_label)
        ax.set_xlim(0, max(last, PAPER_PLATEAU if reaches_paper else 0) * 1.02)
        ax.set_title(label_of("mf_lstm_dqn", mode), fontsize=10)
        ax.set_xlabel("training episode")
        ax.set_ylabel(f"reward per robot (nats, {window}-episode mean)")
        ax.get_legend().remove()
    handles, names = axes[0][0].get_legend_handles_labels()
    rename = {"plateau (mean)": "plateau (mean over seeds)"}
    names = [rename.get(n, n if n.startswith("paper") else f"robot {n}") for n in names]
    if not reaches_paper:
        handles.append(Line2D([], [], color="none"))
        names.append(f"{paper_label}\n(beyond this run's {last:,})")
    fig.legend(
        handles,
        names,
        fontsize=8,
        loc="center left",
        bbox_to_anchor=(1.0, 0.5),
        title="fixed starts: a robot\nkeeps its start cell",
        title_fontsize=8,
    )
    first = rows.iloc[0]
    fig.suptitle(
        f"Per-robot reward during training, {int(first.n_robots)} robots from fixed starts, budget "
        f"{first.budget_pct:g}% (cf. Fig. 4; mean of {rows['seed'].nunique()} seeds)",
        fontsize=11,
    )
    fig.tight_layout()
    return [(fig, "convergence")]


def _scenario_order(teams: pd.DataFrame) -> list[str]:
    return sorted(teams["scenario"].unique(), key=lambda s: (s.startswith("team"), s))[::-1]


def _comparison(rows: pd.DataFrame) -> Drawn:
    teams = team_table(rows)
    drawn = [(_objective_against_robots(teams), "comparison")]
    if BASELINE in set(teams["label"]):
        drawn += [
            (_interval_figure(teams), "comparison_intervals"),
            (_poi_figure(teams), "comparison_poi"),
        ]
    return drawn


def _objective_against_robots(teams: pd.DataFrame) -> plt.Figure:
    table = seed_table(teams, ["label", "scenario", "n_robots"])
    bounds = teams.groupby(["scenario", "n_robots"])["upper_bound"].mean().reset_index()
    scenarios = _scenario_order(teams)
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
                group["n_robots"], group["objective"], label=label, lw=1.5, ms=6, **style.line()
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
            label="certified upper bound",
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
    for scenario in _scenario_order(teams):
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
    for scenario in _scenario_order(teams):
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
        ax.plot([r[x]], [y], ms=8, **style.point())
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
                **style_of(label).line(),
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


def _distribution(rows: pd.DataFrame) -> Drawn:
    rows = rows.assign(label=labels(rows))
    order = label_order(rows["label"])
    palette = {label: style_of(label).color for label in order}
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8))
    box = dict(
        order=order,
        hue="label",
        hue_order=order,
        palette=palette,
        legend=False,
        fliersize=2,
        boxprops={"alpha": 0.55},
    )
    sns.boxplot(data=rows, x="label", y="robot_return", ax=axes[0], **box)
    axes[0].set_xlabel("")
    axes[0].set_ylabel("reward per robot per episode (nats)")
    axes[0].set_title("reward of each robot in each episode (robots pooled)", fontsize=10)
    ratios = within_episode_ratio(rows)
    finite = ratios[np.isfinite(ratios["max_over_min"])]
    sns.boxplot(data=finite, x="label", y="max_over_min", ax=axes[1], **box)
    axes[1].set_yscale("log")
    axes[1].axhline(
        2.5,
        color=style_of("MF-LSTM-DQN").color,
        ls="--",
        lw=1,
        label="paper: MF-LSTM-DQN up to 2.5×",
    )
    axes[1].axhline(6.0, color=style_of("SSPG").color, ls=":", lw=1.2, label="paper: SSPG up to 6×")
    axes[1].set_xlabel("")
    axes[1].set_ylabel("max / min of robots' rewards in an episode")
    axes[1].set_title(
        "within-episode spread among robots (∞: a robot earned nothing, not drawn)", fontsize=10
    )
    axes[1].legend(fontsize=7)
    # the episodes a log axis cannot show are counted above their box, so none vanishes unseen
    unbounded = (~np.isfinite(ratios["max_over_min"])).groupby(ratios["label"]).agg(["sum", "size"])
    for x, label in enumerate(order):
        if label in unbounded.index and unbounded.loc[label, "sum"]:
            k, n = unbounded.loc[label, "sum"], unbounded.loc[label, "size"]
            axes[1].annotate(
                f"∞ in {k} of {n}",
                (x, 1.0),
                xycoords=("data", "axes fraction"),
                xytext=(0, -10),
                textcoords="offset points",
                ha="center",
                fontsize=7,
                color="0.25",
            )
    for ax in axes:
        _wrap_ticks(ax, order)
    first = rows.iloc[0]
    fig.suptitle(
        f"Distribution of reward among {int(first.n_robots)} robots, budget "
        f"{first.budget_pct:g}% (cf. Fig. 6); random starts, so a robot's index carries no "
        "identity and robots are pooled",
        fontsize=11,
    )
    fig.tight_layout()
    return [(fig, "distribution")]


def _wrap_ticks(ax: plt.Axes, order: list[str]) -> None:
    """Category labels on two lines: the method, then its input."""
    ax.set_xticks(range(len(order)))
    ax.set_xticklabels([textwrap.fill(lab.replace(" (", "\n("), 16) for lab in order], fontsize=8)


def _objective_bars(rows: pd.DataFrame) -> Drawn:
    teams = team_table(rows)
    table = seed_table(teams, ["label"])
    table = table.set_index("label").loc[label_order(table["label"])].reset_index()
    fig, ax = plt.subplots(figsize=(7, 3.8))
    for i, r in table.iterrows():
        style = style_of(r["label"])
        ax.bar(i, r["objective"], color=style.color, alpha=0.55, edgecolor=style.color, width=0.7)
        ax.errorbar(
            [i],
            [r["objective"]],
            yerr=[[r["objective"] - r["ci_low"]], [r["ci_high"] - r["objective"]]],
            capsize=4,
            ms=7,
            elinewidth=1.2,
            ecolor="k",
            **style.point(),
        )
    ax.set_xlabel("")
    _wrap_ticks(ax, list(table["label"]))
    ax.set_ylabel("team objective (nats)")
    ax.set_title(f"mean over seeds, {CI_LABEL}", fontsize=10)
    fig.tight_layout()
    return [(fig, "objective")]


# ------------------------------------------------------------------- beyond: sensitivity
def sensitivity_ratios(teams: pd.DataFrame) -> pd.DataFrame:
    """Per world (lengthscale, grid), robots and method × input: the mean over seeds of each
    seed's mean objective divided by SSPG's in the same world and seed (the same evaluation
    episodes), with the 95% Hall t-interval; and the prior's cond Σ."""
    keys = ["lengthscale", "height", "width", "prior_cond", "n_robots", "scenario"]
    return ratios_to_baseline(teams, keys)


def ratios_to_baseline(
    teams: pd.DataFrame, world: list[str], extra: tuple[str, ...] = ()
) -> pd.DataFrame:
    """Per ``world`` columns (and ``extra``, which the baseline's rows do not split by) and
    label: the mean over seeds of each seed's mean objective divided by SSPG's in the same
    world and seed (the same evaluation episodes), with the 95% Hall t-interval."""
    keys = [*world, "seed"]
    by = [*world, *extra, "seed", "label"]
    per_seed = teams.groupby(by, dropna=False)["objective"].mean().reset_index()
    base = per_seed[per_seed["label"] == BASELINE].groupby(keys)["objective"].mean()
    out = []
    for key, group in per_seed.groupby([*world, *extra, "label"], dropna=False):
        ratios = [
            row.objective / base[tuple(row[k] for k in keys)]
            for _, row in group.iterrows()
            if tuple(row[k] for k in keys) in base.index
        ]
        if not ratios:
            continue
        point, low, high = mean_ci(np.asarray(ratios))
        entry = dict(zip([*world, *extra, "label"], key))
        entry.update(ratio=point, ci_low=low, ci_high=high, seeds=len(ratios))
        out.append(entry)
    return pd.DataFrame(out)


def _sensitivity(rows: pd.DataFrame) -> Drawn:
    """Two columns: the lengthscale sweep (at the grid every lengthscale was run on) and the grid
    sweep (at the lengthscale every grid was run on); above, each method's objective over
    SSPG's; below, cond Σ of the prior."""
    from suite.study.claims import sensitivity_teams

    table = sensitivity_ratios(sensitivity_teams(rows))
    worlds = table[["lengthscale", "height"]].drop_duplicates()
    # the base world: the grid with the most lengthscales, the lengthscale with the most grids
    grid = int(worlds.groupby("height")["lengthscale"].nunique().idxmax())
    ell = float(worlds.groupby("lengthscale")["height"].nunique().idxmax())
    sweeps = [
        (
            "lengthscale",
            f"kernel lengthscale ℓ (cells), grid {grid}×{grid}",
            table["height"] == grid,
        ),
        ("height", f"grid side (cells), ℓ = {ell:g}", table["lengthscale"] == ell),
    ]
    sweeps = [sw for sw in sweeps if table.loc[sw[2], sw[0]].nunique() > 1] or sweeps[:1]
    fig, axes = plt.subplots(
        2,
        len(sweeps),
        figsize=(5.4 * len(sweeps) + 2.8, 6.6),
        squeeze=False,
        sharex="col",
        gridspec_kw={"height_ratios": [2.2, 1]},
    )
    order = [lab for lab in label_order(table["label"]) if lab != BASELINE]
    robots = sorted(int(n) for n in table["n_robots"].unique())
    for col, (x, title, mask) in enumerate(sweeps):
        top, bottom = axes[0, col], axes[1, col]
        sub = table[mask]
        for label in order:
            for n in robots:
                group = sub[(sub["label"] == label) & (sub["n_robots"] == n)].sort_values(x)
                if group.empty:
                    continue
                style = style_of(label)
                name = label if len(robots) == 1 else f"{label}, {n} robots"
                top.plot(group[x], group["ratio"], label=name, lw=1.5, ms=6, **style.line())
                top.fill_between(
                    group[x], group["ci_low"], group["ci_high"], color=style.color, alpha=0.12
                )
        top.axhline(1.0, color="0.35", ls=(0, (6, 3)), lw=1.2, label=f"{BASELINE} (= 1)")
        top.set_ylabel(f"team objective / {BASELINE}'s")
        top.set_title(title, fontsize=10)
        cond = sub.drop_duplicates(x).sort_values(x)
        bottom.semilogy(cond[x], cond["prior_cond"], color="0.25", marker="o", lw=1.2)
        low, high = float(cond["prior_cond"].min()), float(cond["prior_cond"].max())
        bottom.set_ylim(low / 4, max(high * 4, low * 40))  # at least a labelled decade
        bottom.yaxis.set_minor_formatter(NullFormatter())
        for xv, value in zip(cond[x], cond["prior_cond"]):
            bottom.annotate(
                f"{value:.2g}",
                (xv, value),
                textcoords="offset points",
                xytext=(0, 6),
                ha="center",
                fontsize=8,
            )
        bottom.set_ylabel("cond Σ (prior)")
        bottom.set_xlabel(title.split(",")[0])
        bottom.set_xticks(sorted(sub[x].unique()))
    axes[0, -1].legend(fontsize=8, loc="center left", bbox_to_anchor=(1.02, 0.5))
    fig.suptitle(
        f"Sensitivity to the world (beyond the paper): each method over {BASELINE} in the same "
        f"world and seed, mean over {int(table['seeds'].max())} seeds, bands: {CI_LABEL}",
        fontsize=10,
    )
    fig.tight_layout()
    return [(fig, "sensitivity")]


# ------------------------------------------------------------------------ beyond: ablation
def _ablation(rows: pd.DataFrame) -> Drawn:
    """One panel per learner input (and scenario): the team objective against the number of
    robots for the learner, each of its variants and the heuristics; the learner in its own
    style, its variants in colours and markers of their own (the same in every panel)."""
    teams = team_table(rows)
    if "variant" not in teams:
        teams = teams.assign(variant=None)
    table = seed_table(teams, ["label", "method", "obs_mode", "variant", "scenario", "n_robots"])
    variants = list(dict.fromkeys(teams["variant"].dropna()))
    # the learner's own colour is the first of "colorblind": its variants take the others
    palette = (sns.color_palette("colorblind", 10)[1:] * 2)[: max(len(variants), 1)]
    markers = ["s", "^", "D", "v", "P", "X", "*", "h"]
    modes = input_modes(teams)
    panels = [(mode, sc) for mode in modes for sc in _scenario_order(teams)]
    fig, axes = plt.subplots(
        1, len(panels), figsize=(5.2 * len(panels) + 3.2, 4.8), squeeze=False, sharey=True
    )
    for ax, (mode, scenario) in zip(axes.flat, panels):
        sub = table[(table["scenario"] == scenario)]
        shown = sub[(sub["obs_mode"] == mode) | sub["obs_mode"].isna()]
        for label in label_order(shown["label"]):
            group = shown[shown["label"] == label].sort_values("n_robots")
            variant = group["variant"].iloc[0]
            if pd.isna(variant):
                kw = style_of(label).line()
                colour = kw["color"]
            else:
                i = variants.index(variant)
                colour = palette[i]
                kw = {"color": colour, "marker": markers[i % len(markers)], "ls": "--"}
            ax.plot(group["n_robots"], group["objective"], label=label, lw=1.5, ms=6, **kw)
            ax.fill_between(
                group["n_robots"], group["ci_low"], group["ci_high"], color=colour, alpha=0.1
            )
        ax.set_title(f"{INPUTS[mode]}, {scenario}", fontsize=10)
        ax.set_xticks(sorted(shown["n_robots"].unique()))
        ax.set_xlabel("robots")
        ax.set_ylabel("team objective (nats)")
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.22))  # hides no band
    fig.suptitle(
        "Ablations of the learner (beyond the paper): each variant trained and evaluated on the "
        f"same worlds and seeds, mean over {int(table['seeds'].max())} seeds, bands: {CI_LABEL}",
        fontsize=10,
    )
    fig.tight_layout()
    return [(fig, "ablation")]


# ------------------------------------------------------------------------ beyond: transfer
def _transfer(rows: pd.DataFrame) -> Drawn:
    """A heat map per learner × input (and scenario): the rows are the team sizes it was
    trained with (moved to every other) and, last, "trained there"; the columns the team size
    it is evaluated with; each value its objective over SSPG's with that team, seed by seed."""
    from suite.study.claims import transfer_teams

    teams = transfer_teams(rows)
    table = ratios_to_baseline(teams, ["scenario", "n_robots"], ("train_robots",))
    table = table[table["label"] != BASELINE]
    panels = [(lab, sc) for lab in label_order(table["label"]) for sc in _scenario_order(teams)]
    counts = sorted(int(n) for n in table["n_robots"].unique())
    width = 0.7 * len(counts) + 3.4
    fig, axes = plt.subplots(1, len(panels), figsize=(width * len(panels), 4.6), squeeze=False)
    for ax, (label, scenario) in zip(axes.flat, panels):
        sub = table[(table["label"] == label) & (table["scenario"] == scenario)]
        moved = sub[sub["train_robots"] != sub["n_robots"]]
        sources = sorted(int(n) for n in moved["train_robots"].unique())
        grid = pd.DataFrame(np.nan, index=[*map(str, sources), "trained there"], columns=counts)
        for r in sub.itertuples():
            if int(r.train_robots) == int(r.n_robots):
                grid.loc["trained there", int(r.n_robots)] = r.ratio
            if int(r.train_robots) in sources:
                grid.loc[str(int(r.train_robots)), int(r.n_robots)] = r.ratio
        spread = max(0.05, float(np.nanmax(np.abs(grid.to_numpy() - 1.0))))
        sns.heatmap(
            grid,
            ax=ax,
            annot=True,
            fmt=".2f",
            annot_kws={"fontsize": 7},
            cmap="RdBu",
            center=1.0,
            vmin=1.0 - spread,
            vmax=1.0 + spread,
            cbar_kws={"label": f"team objective / {BASELINE}'s"},
            linewidths=0.5,
            linecolor="white",
        )
        ax.set_title(f"{label}\n{scenario}", fontsize=9)
        ax.set_xlabel("robots when evaluated")
        ax.set_ylabel("robots when trained")
        ax.tick_params(axis="y", labelrotation=0)
    fig.suptitle(
        "Moving a trained policy to another team size (beyond the paper): objective over "
        f"{BASELINE}'s with the same team, mean over seeds of each seed's ratio",
        fontsize=10,
    )
    fig.tight_layout()
    return [(fig, "transfer")]
