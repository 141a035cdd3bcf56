"""The `distribution` check: Fig. 6: the per-robot reward distribution and the within-episode spread.

Its claims (``claims``: rows → records of ``claims.json``) and its figures (``figures``: rows →
named figures), registered as check ``distribution`` (``suite.study.checks``).
"""

from __future__ import annotations

from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import seaborn as sns  # noqa: E402

from suite.aggregate import (  # noqa: E402
    within_episode_ratio,
)
from suite.labels import (  # noqa: E402
    label_of,
    label_order,
    labels,
    style_of,
)
from suite.stats import (  # noqa: E402
    diff_ci,
    verdict_of,
)
from suite.study.checks.registry import Check, register_check  # noqa: E402
from suite.study.claims import (  # noqa: E402
    PAPER,
    ci_detail,
    learner_modes,
    record,
)
from suite.study.figures import (  # noqa: E402
    Drawn,
    wrap_ticks,
)

# ------------------------------------------------------------------------------ claims


def claims(rows: pd.DataFrame) -> list[dict[str, Any]]:
    ratios = within_episode_ratio(rows)
    by_seed = ratios.groupby(["label", "method", "obs_mode", "seed"], dropna=False)["max_over_min"]
    p90 = by_seed.quantile(0.9)
    medians = by_seed.median()
    medians = medians.reset_index()
    out = []

    sspg = medians[medians["method"] == "sspg"].set_index("seed")["max_over_min"]
    statistic = (
        "median over episodes of the within-episode max/min of robots' rewards (mean over seeds)"
    )
    for mode in learner_modes(rows):
        sub = medians[(medians["method"] == "mf_lstm_dqn") & (medians["obs_mode"] == mode)]
        label = label_of("mf_lstm_dqn", mode)
        mean, ci = ci_detail(sub["max_over_min"])
        out.append(
            record(
                f"Under {label} robots' rewards in an episode vary by at most 2.5×",
                statistic,
                mean,
                PAPER["mf_ratio"],
                verdict_of(ci["ci_low"], ci["ci_high"], PAPER["mf_ratio"], above=False),
                input=mode,
                by_seed=sub["max_over_min"].tolist(),
                p90_by_seed=[
                    float(p90[k]) for k in p90.index if k[1] == "mf_lstm_dqn" and k[2] == mode
                ],
                **ci,
            )
        )
        if len(sspg):
            d, lo, hi = diff_ci(sspg.to_numpy(float), sub["max_over_min"].to_numpy(float))
            out.append(
                record(
                    f"{label} spreads reward more evenly among robots than SSPG",
                    "SSPG's statistic − MF-LSTM-DQN's (median within-episode max/min, mean over seeds)",
                    d,
                    0.0,
                    verdict_of(lo, hi, 0.0),
                    input=mode,
                    ci_low=lo,
                    ci_high=hi,
                    interval="95% Welch t-interval over seeds",
                )
            )
    if len(sspg):
        mean, ci = ci_detail(sspg)
        out.append(
            record(
                "Under SSPG robots' rewards in an episode vary by up to 6×",
                statistic,
                mean,
                PAPER["sspg_ratio"],
                verdict_of(ci["ci_low"], ci["ci_high"], PAPER["sspg_ratio"], above=False),
                by_seed=sspg.tolist(),
                p90_by_seed=[float(p90[k]) for k in p90.index if k[1] == "sspg"],
                **ci,
            )
        )
    return out


# ----------------------------------------------------------------------------- figures


def figures(rows: pd.DataFrame) -> Drawn:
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
        wrap_ticks(ax, order)
    first = rows.iloc[0]
    fig.suptitle(
        f"Distribution of reward among {int(first.n_robots)} robots, budget "
        f"{first.budget_pct:g}% (cf. Fig. 6); random starts, so a robot's index carries no "
        "identity and robots are pooled",
        fontsize=11,
    )
    fig.tight_layout()
    return [(fig, "distribution")]


CHECK = register_check(
    Check(
        name="distribution",
        kinds=("evaluate",),
        claims=claims,
        figures=figures,
    )
)
