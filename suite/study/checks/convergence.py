"""The `convergence` check: Fig. 4: the per-robot reward against the training episode, and its plateau.

Its claims (``claims``: rows → records of ``claims.json``) and its figures (``figures``: rows →
named figures), registered as check ``convergence`` (``suite.study.checks``).
"""

from __future__ import annotations

from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import seaborn as sns  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from suite.aggregate import (  # noqa: E402
    plateau_band,
    plateau_episode,
    smoothing_window,
)
from suite.labels import (  # noqa: E402
    input_modes,
    label_of,
)
from suite.stats import (  # noqa: E402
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
)

# ------------------------------------------------------------------------------ claims


#: "about 1,500 episodes": a plateau no later than a third past it
PLATEAU_LIMIT = PAPER["plateau_episode"] * 4 / 3


#: trained at least this many episodes, a plateau before PLATEAU_LIMIT can be seen to hold
PLATEAU_MIN_TRAINING = 3000


def claims(rows: pd.DataFrame) -> list[dict[str, Any]]:
    out = []
    total = int(rows["episode"].max())
    window = smoothing_window(total)
    for mode in learner_modes(rows):
        sub = rows[rows["obs_mode"] == mode]
        label = label_of("mf_lstm_dqn", mode)
        plateaus, spreads, bands = [], [], []
        for _, seed_rows in sub.groupby("seed"):
            teams = seed_rows.groupby("episode")["team_return"].first().sort_index()
            p = plateau_episode(teams.to_numpy(), window)
            plateaus.append(p)
            final = teams.to_numpy()[len(teams) - max(1, len(teams) // 10) :].mean()
            bands.append(plateau_band(teams.to_numpy(), window) / abs(final))
            after = seed_rows[seed_rows["episode"] >= p]
            robots = after.groupby("robot")["robot_return"].mean()
            spreads.append(robots.max() / robots.min() if robots.min() > 0 else np.inf)
        mean, ci = ci_detail(np.array(plateaus, float))
        if ci["ci_low"] > PLATEAU_LIMIT:
            verdict = "refuted"
        elif ci["ci_high"] <= PLATEAU_LIMIT and total >= PLATEAU_MIN_TRAINING:
            verdict = "confirmed"
        else:
            verdict = "inconclusive"
        eps = sub["epsilon"].to_numpy() if "epsilon" in sub else np.array([])
        exploring = (
            sub.loc[sub["epsilon"] > eps.min(), "episode"] if len(eps) else sub["episode"][:0]
        )
        explored = int(exploring.max()) if len(exploring) else 0  # 0: ε never decayed
        out.append(
            record(
                f"{label}'s team reward reaches a plateau by about "
                f"{PAPER['plateau_episode']:,} episodes",
                f"plateau episode: the first after which the {window}-episode mean team return "
                "stays within 5% of its final level (or 4 standard errors of that mean, if wider; "
                "mean over seeds)",
                mean,
                PLATEAU_LIMIT,
                verdict,
                input=mode,
                plateau_by_seed=plateaus,
                band_by_seed=bands,
                trained_episodes=total,
                exploration_ends_at_episode=explored,
                window=window,
                rule=f"confirmed if the interval lies at or below {PLATEAU_LIMIT:.0f} (a third "
                f"past 1,500) and training ran ≥ {PLATEAU_MIN_TRAINING} episodes; refuted if "
                "it lies above",
                **ci,
            )
        )
        mean, ci = ci_detail(spreads)
        out.append(
            record(
                f"At the plateau, {label}'s robots' rewards differ by up to 50% (fixed starts)",
                "max / min of the robots' mean rewards after the plateau (mean over seeds)",
                mean,
                PAPER["plateau_spread"],
                verdict_of(ci["ci_low"], ci["ci_high"], PAPER["plateau_spread"], above=False),
                input=mode,
                spread_by_seed=[float(s) for s in spreads],
                **ci,
            )
        )
    return out


# ----------------------------------------------------------------------------- figures


#: the paper's plateau of the training curves (Fig. 4)
PAPER_PLATEAU = 1500


def figures(rows: pd.DataFrame) -> Drawn:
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


CHECK = register_check(
    Check(
        name="convergence",
        kinds=("convergence",),
        claims=claims,
        figures=figures,
    )
)
