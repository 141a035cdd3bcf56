"""The figures of each study (seaborn), and the aggregates behind them (IQM, 95% intervals)."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import seaborn as sns  # noqa: E402

from suite.plotting import config_from_row, plot_residual_uncertainty  # noqa: E402
from suite.stats import stratified_bootstrap_ci  # noqa: E402
from suite.study.spec import StudySpec  # noqa: E402

sns.set_theme(style="whitegrid", context="notebook")


def make_figures(spec: StudySpec, rows: pd.DataFrame, out: Path) -> list[Path]:
    """Draw the study's figure(s) into ``out``; returns the PNG paths."""
    if rows.empty:
        return []
    drawer = {
        "uncertainty": _uncertainty,
        "scaling": _scaling,
        "convergence": _convergence,
        "comparison": _comparison,
        "distribution": _distribution,
    }.get(spec.name.split("_")[0], _objective_bars)  # comparison_medium draws as comparison
    paths = drawer(rows, out)
    plt.close("all")
    return paths


def team_table(rows: pd.DataFrame) -> pd.DataFrame:
    """One row per method × robots × budget × seed × episode: the team's objective and bound."""
    keys = ["method", "label", "n_robots", "budget_pct", "budget_moves", "seed", "episode"]
    rows = rows.assign(label=_labels(rows))
    agg = {"objective": ("objective", "first"), "team_return": ("team_return", "first")}
    if "upper_bound" in rows:
        agg["upper_bound"] = ("upper_bound", "first")
    return rows.groupby(keys, dropna=False).agg(**agg).reset_index()


def iqm_table(teams: pd.DataFrame, by: list[str], value: str = "objective") -> pd.DataFrame:
    """IQM of ``value`` over seeds (each seed's mean over episodes) with a 95% stratified interval."""
    out = []
    for key, group in teams.groupby(by, dropna=False, sort=True):
        per_seed = group.groupby("seed")[value].mean().to_numpy()
        point, low, high = stratified_bootstrap_ci(per_seed)
        entry = dict(zip(by, key if isinstance(key, tuple) else (key,)))
        entry.update({value: point, "ci_low": low, "ci_high": high, "seeds": len(per_seed)})
        out.append(entry)
    return pd.DataFrame(out)


def _labels(rows: pd.DataFrame) -> pd.Series:
    """Method names, with the training length where a method was run at several."""
    labels = rows["method"].astype(str)
    if "train_episodes" not in rows:
        return labels
    stages = rows.groupby("method")["train_episodes"].nunique()
    several = rows["method"].map(stages).fillna(0) > 1
    episodes = rows["train_episodes"].astype("Int64").astype(str)
    return labels.where(~several, labels + " after " + episodes + " episodes")


def _uncertainty(rows: pd.DataFrame, out: Path) -> list[Path]:
    rows = rows.assign(label=_labels(rows))
    ordered = rows.sort_values(["method", "train_episodes"], na_position="last")
    panels = list(dict.fromkeys(ordered["label"]))
    order = sorted(panels, key=lambda p: (not p.startswith("mf_lstm_dqn"), panels.index(p)))
    fig, axes = plt.subplots(1, len(order), figsize=(4.6 * len(order), 4.4), squeeze=False)
    for ax, label in zip(axes[0], order):
        team = rows[(rows["label"] == label) & (rows["episode"] == 0) & (rows["seed"] == 0)]
        team = team.sort_values("robot")
        config = config_from_row(team.iloc[0])
        paths = [json.loads(p) for p in team["path"]]
        title = f"{label}\nobjective {team['objective'].iloc[0]:.1f} nats"
        plot_residual_uncertainty(config, paths, ax=ax, title=title, colorbar=ax is axes[0][-1])
    fig.suptitle(
        "Residual uncertainty at the end of an episode (cf. the paper's Fig. 2)", fontsize=11
    )
    fig.tight_layout()
    path = out / "uncertainty.png"
    fig.savefig(path, dpi=110)
    return [path]


def scaling_fit(rows: pd.DataFrame) -> tuple[float, float, float]:
    """Least-squares line of seconds per episode against robots: (slope, intercept, R²)."""
    x, y = rows["n_robots"].to_numpy(float), rows["seconds_per_episode"].to_numpy(float)
    slope, intercept = np.polyfit(x, y, 1)
    fit = slope * x + intercept
    total = np.sum((y - y.mean()) ** 2)
    r2 = 1.0 - np.sum((y - fit) ** 2) / total if total > 0 else 1.0
    return float(slope), float(intercept), float(r2)


def _scaling(rows: pd.DataFrame, out: Path) -> list[Path]:
    slope, intercept, r2 = scaling_fit(rows)
    fig, ax = plt.subplots(figsize=(5.5, 4))
    sns.scatterplot(
        data=rows,
        x="n_robots",
        y=rows["seconds_per_episode"] * 1e3,
        hue="seed",
        ax=ax,
        palette="deep",
    )
    xs = np.linspace(rows["n_robots"].min(), rows["n_robots"].max(), 50)
    ax.plot(
        xs,
        (slope * xs + intercept) * 1e3,
        "k--",
        lw=1.2,
        label=f"fit: {slope * 1e3:.2f} ms/robot, R² = {r2:.3f}",
    )
    ax.set_xlabel("robots")
    ax.set_ylabel("training time per episode (ms)")
    ax.set_title("MF-LSTM-DQN training time per episode (cf. Fig. 3)", fontsize=11)
    ax.legend(fontsize=8, title="seed", title_fontsize=8)
    fig.tight_layout()
    path = out / "scaling.png"
    fig.savefig(path, dpi=110)
    return [path]


def _convergence(rows: pd.DataFrame, out: Path) -> list[Path]:
    window = max(5, int(rows["episode"].max() // 30))
    per_robot = rows.groupby(["episode", "robot"])["robot_return"].mean().reset_index()
    per_robot["smoothed"] = per_robot.groupby("robot")["robot_return"].transform(
        lambda s: s.rolling(window, min_periods=1).mean()
    )
    fig, ax = plt.subplots(figsize=(7, 4.2))
    sns.lineplot(
        data=per_robot, x="episode", y="smoothed", hue="robot", palette="tab10", ax=ax, lw=1.3
    )
    ax.set_ylabel(f"reward per robot (nats, {window}-episode mean)")
    ax.set_xlabel("training episode")
    first = rows.iloc[0]
    ax.set_title(
        f"Per-robot reward during training, {int(first.n_robots)} robots, budget "
        f"{first.budget_pct:g}% (cf. Fig. 4; mean of {rows['seed'].nunique()} seeds)",
        fontsize=10,
    )
    fig.tight_layout()
    path = out / "convergence.png"
    fig.savefig(path, dpi=110)
    return [path]


def _comparison(rows: pd.DataFrame, out: Path) -> list[Path]:
    teams = team_table(rows)
    table = iqm_table(teams, ["label", "budget_pct", "n_robots"])
    bounds = teams.groupby(["budget_pct", "n_robots"])["upper_bound"].mean().reset_index()
    budgets = sorted(teams["budget_pct"].unique())
    fig, axes = plt.subplots(
        1, len(budgets), figsize=(6.2 * len(budgets), 4.4), squeeze=False, sharey=True
    )
    palette = dict(
        zip(sorted(table["label"].unique()), sns.color_palette("deep", table["label"].nunique()))
    )
    for ax, pct in zip(axes[0], budgets):
        sub = table[table["budget_pct"] == pct]
        for label, group in sub.groupby("label"):
            group = group.sort_values("n_robots")
            ax.plot(
                group["n_robots"],
                group["objective"],
                "o-",
                color=palette[label],
                label=label,
                lw=1.5,
            )
            ax.fill_between(
                group["n_robots"],
                group["ci_low"],
                group["ci_high"],
                color=palette[label],
                alpha=0.2,
            )
        b = bounds[bounds["budget_pct"] == pct].sort_values("n_robots")
        ax.plot(b["n_robots"], b["upper_bound"], "k--", lw=1.2, label="certified upper bound")
        ax.set_title(f"budget {pct:g}%")
        ax.set_xticks(sorted(sub["n_robots"].unique()))
        ax.set_xlabel("robots")
        ax.set_ylabel("team objective (nats, IQM, 95% CI)")
    axes[0][-1].legend(fontsize=8, loc="center left", bbox_to_anchor=(1.02, 0.5))
    fig.suptitle("Team objective against the number of robots (cf. Fig. 5)", fontsize=11)
    fig.tight_layout()
    path = out / "comparison.png"
    fig.savefig(path, dpi=110)
    return [path]


def _distribution(rows: pd.DataFrame, out: Path) -> list[Path]:
    rows = rows.assign(label=_labels(rows))
    per_robot = rows.groupby(["label", "seed", "robot"])["robot_return"].mean().reset_index()
    fig, ax = plt.subplots(figsize=(7, 4.2))
    sns.boxplot(data=rows, x="label", y="robot_return", ax=ax, color="0.85", fliersize=2)
    sns.stripplot(
        data=per_robot,
        x="label",
        y="robot_return",
        ax=ax,
        hue="robot",
        palette="tab10",
        size=5,
        dodge=False,
    )
    ax.set_xlabel("")
    ax.set_ylabel("reward per robot per episode (nats)")
    first = rows.iloc[0]
    ax.set_title(
        f"Distribution of reward among {int(first.n_robots)} robots, budget {first.budget_pct:g}% "
        "(cf. Fig. 6; dots: each robot's mean)",
        fontsize=10,
    )
    ax.legend(title="robot", fontsize=7, ncol=2)
    fig.tight_layout()
    path = out / "distribution.png"
    fig.savefig(path, dpi=110)
    return [path]


def _objective_bars(rows: pd.DataFrame, out: Path) -> list[Path]:
    teams = team_table(rows)
    table = iqm_table(teams, ["label"])
    fig, ax = plt.subplots(figsize=(6, 3.6))
    sns.barplot(data=table, x="label", y="objective", ax=ax, color="0.7")
    ax.errorbar(
        range(len(table)),
        table["objective"],
        yerr=[table["objective"] - table["ci_low"], table["ci_high"] - table["objective"]],
        fmt="none",
        color="k",
    )
    ax.set_xlabel("")
    ax.set_ylabel("team objective (nats, IQM, 95% CI)")
    fig.tight_layout()
    path = out / "objective.png"
    fig.savefig(path, dpi=110)
    return [path]
