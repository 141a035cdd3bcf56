"""The `protocol` check: the paper's own protocol, with the same selection for its baselines.

The paper keeps "the episode yielding the highest reward" of training as its final solution. A
protocol cell trains the learner for N episodes (its ``phase = "training"`` rows, one per
episode) and every baseline plays N episodes from the same start sets in the same order (SSPG
exploring with the learner's ε schedule, RW as it is), so that each method's best of N is the
same selection; every method is also evaluated on the study's evaluation episodes
(``phase = "evaluation"``: the learner's greedy policy, SSPG itself). Under each reading of the
start rule (a random start for every training episode, Sec. V; fixed start cells per seed,
Fig. 4) and in each setting, three claims on the seed-paired difference (mean over seeds with
its 95% Hall t-interval, against 0): the final solution beats SSPG's mean; the final solution
beats SSPG's best of N; the greedy policy beats SSPG. Then each "for more than three robots,
in every setting", as the paper claims it.
"""

from __future__ import annotations

from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from suite.aggregate import scenarios  # noqa: E402
from suite.labels import display_name, label_of, learns, style_of  # noqa: E402
from suite.stats import CI_LABEL, mean_ci, verdict_of  # noqa: E402
from suite.study.checks.registry import Check, Drawn, register_check  # noqa: E402
from suite.study.claims import everywhere, record  # noqa: E402
from suite.style import line_kwargs  # noqa: E402

#: how each reading of the start rule is named in claims and figures
READINGS = {
    "fixed": "fixed start cells per seed (Fig. 4)",
    "random": "a random start every training episode (Sec. V)",
}
SETTING = ["start_rule", "scenario", "n_robots"]
#: the per-seed values the claims compare: name → (phase, method kind, how episodes are reduced)
VALUES = {
    "final": ("training", "learner", "max"),
    "greedy": ("evaluation", "learner", "mean"),
    "sspg_mean": ("evaluation", "sspg", "mean"),
    "sspg_best": ("training", "sspg", "max"),
    "rw_best": ("training", "rw", "max"),
}


def seed_values(rows: pd.DataFrame) -> pd.DataFrame:
    """One row per setting × seed: the learner's final solution (its best training episode) and
    greedy policy (its mean evaluation objective), SSPG's mean and best of N, RW's best of N, N
    and the learner's label."""
    rows = rows.assign(scenario=scenarios(rows))
    value = rows["objective"].where(rows["phase"] == "evaluation", rows["team_return"])
    rows = rows.assign(value=value)
    learner_rows = rows[rows["method"].map(learns)]
    out = []
    for key, group in rows.groupby([*SETTING, "seed"], sort=True):
        entry: dict[str, Any] = dict(zip([*SETTING, "seed"], key))
        for name, (phase, kind, how) in VALUES.items():
            method = group["method"].map(learns) if kind == "learner" else group["method"] == kind
            sub = group[method & (group["phase"] == phase)]["value"]
            entry[name] = float(getattr(sub, how)()) if len(sub) else np.nan
        entry["n_episodes"] = int(
            ((group["phase"] == "training") & group["method"].map(learns)).sum()
        )
        out.append(entry)
    table = pd.DataFrame(out)
    if not learner_rows.empty:
        first = learner_rows.iloc[0]
        table["learner"] = label_of(first["method"], first.get("obs_mode"))
    return table


#: the claims: (statistic's left value, right value, the claim's wording)
CLAIMS = (
    (
        "final",
        "sspg_mean",
        "{l}'s final solution (best of {n} training episodes) beats SSPG's mean",
    ),
    ("final", "sspg_best", "{l}'s final solution beats SSPG's best of {n} episodes"),
    ("greedy", "sspg_mean", "{l}'s greedy policy beats SSPG"),
)
#: under which protocol each claim's verdict is reached (its record's ``protocol``)
PROTOCOLS = {
    ("final", "sspg_mean"): "the paper's: {r}; the learner's best of {n} training episodes as its "
    "final solution, against SSPG's mean over the evaluation episodes",
    ("final", "sspg_best"): "the paper's: {r}; the learner's best of {n} training episodes as its "
    "final solution, against SSPG's best of as many episodes on the same start sets in the same "
    "order (the same best-of-N selection)",
    ("greedy", "sspg_mean"): "{r}; the learner's greedy policy after {n} training episodes "
    "against SSPG, both on the evaluation episodes (no best-of-N)",
}


def claims(rows: pd.DataFrame) -> list[dict[str, Any]]:
    table = seed_values(rows)
    if table.empty or "learner" not in table:
        return []
    label = table["learner"].iloc[0]
    out: list[dict[str, Any]] = []
    for left, right, words in CLAIMS:
        for rule, by_rule in table.groupby("start_rule", sort=False):
            n = int(by_rule["n_episodes"].max())
            text = words.format(l=label, n=f"{n:,}")
            seeds = int(by_rule["seed"].nunique())
            protocol = PROTOCOLS[(left, right)].format(r=READINGS[rule], n=f"{n:,}")
            protocol += f"; {seeds} seed{'s' if seeds != 1 else ''}"
            first = len(out)
            verdicts = []
            for (scenario, robots), group in by_rule.groupby(["scenario", "n_robots"]):
                diff = (group[left] - group[right]).dropna().to_numpy()
                if len(diff) == 0:
                    continue
                mean, low, high = mean_ci(diff)
                verdict = verdict_of(low, high, 0.0)
                if robots > 3:  # the paper's claim is for more than three robots
                    verdicts.append(verdict)
                out.append(
                    record(
                        f"{text} ({READINGS[rule]}, {scenario}, {robots} robots)",
                        f"mean over seeds of {left} − {right} (nats), seeds paired by their "
                        "start sets",
                        mean,
                        0.0,
                        verdict,
                        start_rule=rule,
                        scenario=scenario,
                        n_robots=int(robots),
                        seeds=len(diff),
                        ci_low=low,
                        ci_high=high,
                        interval="95% Hall t-interval over seeds"
                        if len(diff) > 1
                        else "none: one seed gives no interval",
                        **{k: float(group[k].mean()) for k in (left, right)},
                        episodes=n,
                    )
                )
            if verdicts:
                out.append(
                    everywhere(
                        f"{text} ({READINGS[rule]}), for more than three robots, in every setting",
                        "settings confirmed",
                        verdicts,
                        start_rule=rule,
                    )
                )
            for rec in out[first:]:
                rec["protocol"] = protocol
    return out


def figures(rows: pd.DataFrame) -> Drawn:
    table = seed_values(rows)
    if table.empty or "learner" not in table:
        return []
    label = table["learner"].iloc[0]
    shown = {
        "final": f"{label}: final solution (best of N)",
        "greedy": f"{label}: greedy policy",
        "sspg_best": "SSPG: best of N (ε-greedy)",
        "rw_best": "RW: best of N",
    }
    styles = {
        "final": style_of(label),
        "greedy": style_of(label),
        "sspg_best": style_of("SSPG"),
        "rw_best": style_of("RW"),
    }
    panels = list(table.groupby(["start_rule", "scenario"], sort=False))
    fig, axes = plt.subplots(1, len(panels), figsize=(5.0 * len(panels) + 2.8, 4.4), squeeze=False)
    for ax, ((rule, scenario), group) in zip(axes[0], panels):
        for name, text in shown.items():
            ratio = group.assign(r=group[name] / group["sspg_mean"])
            points = []
            for robots, sub in ratio.groupby("n_robots"):
                values = sub["r"].dropna().to_numpy()
                if len(values):
                    points.append((robots, *mean_ci(values)))
            if not points:
                continue
            x, mean, low, high = (np.array(v, dtype=float) for v in zip(*points))
            kwargs = line_kwargs(styles[name])
            if name == "greedy":
                kwargs["ls"] = ":"
            ax.plot(x, mean, label=text, lw=1.5, ms=6, **kwargs)
            ax.fill_between(x, low, high, color=styles[name].color, alpha=0.12)
        ax.axhline(1.0, color="0.3", lw=1.0, ls="--", label="SSPG's mean (= 1)")
        ax.set_title(f"{READINGS[rule]}\n{scenario}", fontsize=10)
        ax.set_xticks(sorted(group["n_robots"].unique()))
        ax.set_xlabel("robots")
        ax.set_ylabel("team objective / SSPG's mean")
    axes[0][-1].legend(fontsize=8, loc="center left", bbox_to_anchor=(1.02, 0.5))
    fig.suptitle(
        f"The paper's protocol: {display_name('mf_lstm_dqn')}'s final solution against the same "
        f"selection for the baselines; mean over seeds, bands: {CI_LABEL}",
        fontsize=11,
    )
    fig.tight_layout()
    return [(fig, "protocol")]


def tables(rows: pd.DataFrame) -> list[tuple[str, pd.DataFrame]]:
    table = seed_values(rows)
    if table.empty:
        return []
    means = (
        table.groupby(SETTING)[list(VALUES)]
        .mean()
        .round(2)
        .reset_index()
        .rename(columns={"start_rule": "start rule", "n_robots": "robots"})
    )
    return [
        ("Mean over seeds of each value (nats): final = the learner's best training episode", means)
    ]


CHECK = register_check(
    Check(name="protocol", kinds=("protocol",), claims=claims, figures=figures, tables=tables)
)
