"""The `uncertainty` check: Fig. 2: residual uncertainty of MF-LSTM-DQN early and trained, beside SSPG and RW.

Its claims (``claims``: rows → records of ``claims.json``) and its figures (``figures``: rows →
named figures), registered as check ``uncertainty`` (``suite.study.checks``).
"""

from __future__ import annotations

import json
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from suite.aggregate import (  # noqa: E402
    residual_variance,
    team_table,
)
from suite.env.inputs import obs_modes  # noqa: E402
from suite.labels import (  # noqa: E402
    label_of,
    label_order,
    labels,
)
from suite.plotting import add_path_legend, plot_residual_uncertainty  # noqa: E402
from suite.schema import config_from_row  # noqa: E402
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


#: Fig. 2's "comparable to SSPG's": at least this fraction of SSPG's objective
COMPARABLE = 0.9


def claims(rows: pd.DataFrame) -> list[dict[str, Any]]:
    out = []
    variance: dict[tuple, float] = {}
    for key, team in rows.groupby(
        ["method", "obs_mode", "train_episodes", "seed", "episode"], dropna=False
    ):
        team = team.sort_values("robot")
        config = config_from_row(team.iloc[0])
        variance[key] = float(
            residual_variance(config, [json.loads(p) for p in team["path"]]).mean()
        )
    res = pd.Series(variance).rename_axis(
        ["method", "obs_mode", "train_episodes", "seed", "episode"]
    )
    res = res.rename("residual").reset_index()
    teams = team_table(rows)
    sspg = teams[teams["method"] == "sspg"].groupby("seed")["objective"].mean()
    for mode in learner_modes(rows):
        mf = res[(res["method"] == "mf_lstm_dqn") & (res["obs_mode"] == mode)]
        stages = sorted(mf["train_episodes"].dropna().astype(int).unique())
        label = label_of("mf_lstm_dqn", mode)
        if len(stages) < 2:
            continue
        early, trained = stages[0], stages[-1]
        per_seed = mf.groupby(["train_episodes", "seed"])["residual"].mean()
        e, t = per_seed.loc[early], per_seed.loc[trained]
        seeds = sorted(set(e.index) & set(t.index))
        diff = (t.loc[seeds] - e.loc[seeds]).to_numpy()
        mean, ci = ci_detail(diff)
        out.append(
            record(
                f"After training, {label} leaves less residual uncertainty than early in training",
                "mean residual posterior variance, trained − early (mean over seeds)",
                mean,
                0.0,
                verdict_of(ci["ci_low"], ci["ci_high"], 0.0, above=False),
                input=mode,
                early_episodes=int(early),
                trained_episodes=int(trained),
                paper_trained_episodes=PAPER["trained_episodes"],
                early_residual=float(e.loc[seeds].mean()),
                trained_residual=float(t.loc[seeds].mean()),
                seeds=len(seeds),
                **ci,
            )
        )
        mf_obj = (
            teams[
                (teams["method"] == "mf_lstm_dqn")
                & (teams["obs_mode"] == mode)
                & (teams["train_episodes"] == trained)
            ]
            .groupby("seed")["objective"]
            .mean()
        )
        common = sorted(set(mf_obj.index) & set(sspg.index))
        if common:
            ratio = (mf_obj.loc[common] / sspg.loc[common]).to_numpy()
            mean, ci = ci_detail(ratio)
            out.append(
                record(
                    f"Trained {label} collects an objective comparable to SSPG's "
                    f"(at least {COMPARABLE:.0%} of it)",
                    "objective of trained MF-LSTM-DQN / SSPG's, per seed (mean over seeds)",
                    mean,
                    COMPARABLE,
                    verdict_of(ci["ci_low"], ci["ci_high"], COMPARABLE),
                    input=mode,
                    trained_episodes=int(trained),
                    mf_objective=float(mf_obj.loc[common].mean()),
                    sspg_objective=float(sspg.loc[common].mean()),
                    seeds=len(common),
                    **ci,
                )
            )
    return out


# ----------------------------------------------------------------------------- figures


def figures(rows: pd.DataFrame) -> Drawn:
    rows = rows.assign(label=labels(rows))
    first = rows[(rows["episode"] == 0) & (rows["seed"] == 0)]
    panels: list[str] = []
    for mode in obs_modes():  # each learner input: early, then trained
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


CHECK = register_check(
    Check(
        name="uncertainty",
        kinds=("evaluate",),
        claims=claims,
        figures=figures,
    )
)
