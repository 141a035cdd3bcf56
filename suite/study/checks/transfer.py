"""The `transfer` check: beyond the paper: learners trained with one team size, evaluated with others.

Its claims (``claims``: rows → records of ``claims.json``) and its figures (``figures``: rows →
named figures), registered as check ``transfer`` (``suite.study.checks``).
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
    team_table,
)
from suite.labels import (  # noqa: E402
    input_modes,
    label_of,
    label_order,
    learns,
)
from suite.study.checks.registry import Check, register_check  # noqa: E402
from suite.study.claims import (  # noqa: E402
    BEYOND_PREFIX,
    beats,
    everywhere,
    per_seed,
)
from suite.study.figures import (  # noqa: E402
    BASELINE,
    Drawn,
    ratios_to_baseline,
    scenario_order,
)

# ------------------------------------------------------------------------------ claims


def transfer_teams(rows: pd.DataFrame) -> pd.DataFrame:
    """``team_table`` with ``train_robots``, the team size a learner was trained with (its own
    robot count where it was not moved, and for the heuristics)."""
    trained = rows["train_robots"] if "train_robots" in rows else pd.Series(np.nan, rows.index)
    return team_table(rows.assign(train_robots=trained.fillna(rows["n_robots"])), ("train_robots",))


def claims(rows: pd.DataFrame) -> list[dict[str, Any]]:
    """Each learner trained with n robots and evaluated with m ≠ n against the same learner
    trained with m, per scenario: "the move costs reward", the difference of the seed means
    (trained with m − moved from n) with its Welch interval and the probability that a seed
    trained with m beats a moved seed; then whether it holds at every m, per n."""
    teams = transfer_teams(rows)
    out: list[dict[str, Any]] = []
    for method in [m for m in dict.fromkeys(teams["method"]) if learns(m)]:
        ours = teams[teams["method"] == method]
        for mode in input_modes(ours):
            mine = ours[ours["obs_mode"] == mode]
            label = label_of(method, mode)
            moved_from = mine.loc[mine["train_robots"] != mine["n_robots"], "train_robots"]
            for n in sorted(int(v) for v in moved_from.unique()):
                settings = []
                for (scenario, m), group in mine.groupby(["scenario", "n_robots"]):
                    if m == n:
                        continue
                    native = per_seed(group[group["train_robots"] == m]).to_numpy()
                    moved = per_seed(group[group["train_robots"] == n]).to_numpy()
                    if not len(native) or not len(moved):
                        continue
                    settings.append(
                        beats(
                            f"{BEYOND_PREFIX}{label} trained with {n} robots earns less with {m} "
                            f"robots than one trained with {m} ({scenario})",
                            f"mean team objective over seeds, trained with {m} − trained with {n} "
                            "(nats)",
                            native,
                            moved,
                            input=mode,
                            scenario=scenario,
                            train_robots=n,
                            n_robots=int(m),
                            trained_there=float(native.mean()),
                            moved=float(moved.mean()),
                            ratio=float(moved.mean() / native.mean()),
                        )
                    )
                if settings:
                    settings.append(
                        everywhere(
                            f"{BEYOND_PREFIX}{label} trained with {n} robots earns less at every "
                            "other robot count than one trained there",
                            "robot counts where the difference's interval lies above 0",
                            [r["verdict"] for r in settings],
                            input=mode,
                            train_robots=n,
                        )
                    )
                out += settings
    return out


# ----------------------------------------------------------------------------- figures


def figures(rows: pd.DataFrame) -> Drawn:
    """A heat map per learner × input (and scenario): the rows are the team sizes it was
    trained with (moved to every other) and, last, "trained there"; the columns the team size
    it is evaluated with; each value its objective over SSPG's with that team, seed by seed."""

    teams = transfer_teams(rows)
    table = ratios_to_baseline(teams, ["scenario", "n_robots"], ("train_robots",))
    table = table[table["label"] != BASELINE]
    panels = [(lab, sc) for lab in label_order(table["label"]) for sc in scenario_order(teams)]
    counts = sorted(int(n) for n in table["n_robots"].unique())
    width = 0.7 * len(counts) + 3.4
    cols = 1 if len(panels) < 2 or width > 8 else 2  # stacked: a page wide at most, not a strip
    nrows = -(-len(panels) // cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(width * cols, 4.0 * nrows + 0.6), squeeze=False)
    for ax in list(axes.flat)[len(panels) :]:
        ax.set_visible(False)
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


CHECK = register_check(
    Check(
        name="transfer",
        kinds=("evaluate",),
        claims=claims,
        figures=figures,
    )
)
