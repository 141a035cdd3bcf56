"""The `sensitivity` check: beyond the paper: methods against SSPG as the lengthscale and the grid vary.

Its claims (``claims``: rows → records of ``claims.json``) and its figures (``figures``: rows →
named figures), registered as check ``sensitivity`` (``suite.study.checks``).
"""

from __future__ import annotations

from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.ticker import NullFormatter  # noqa: E402

from suite.aggregate import (  # noqa: E402
    team_table,
)
from suite.labels import (  # noqa: E402
    input_modes,
    label_order,
    learns,
    style_of,
)
from suite.stats import (  # noqa: E402
    CI_LABEL,
)
from suite.study.checks.registry import Check, register_check  # noqa: E402
from suite.study.claims import (  # noqa: E402
    outperforms,
)
from suite.study.figures import (  # noqa: E402
    BASELINE,
    Drawn,
    ratios_to_baseline,
)
from suite.style import line_kwargs  # noqa: E402

# ------------------------------------------------------------------------------ claims


#: the world columns the sensitivity study varies (one at a time) and records
SENSITIVITY_WORLD = ("lengthscale", "height", "width", "prior_cond")


def sensitivity_teams(rows: pd.DataFrame) -> pd.DataFrame:
    """``team_table`` per world of the sensitivity study, its scenario naming the world:
    "ℓ = 0.5, 19×19, team budget 40%"."""
    teams = team_table(rows, SENSITIVITY_WORLD)
    teams["scenario"] = [
        f"ℓ = {ell:g}, {int(h)}×{int(w)}, {s}"
        for ell, h, w, s in zip(
            teams["lengthscale"], teams["height"], teams["width"], teams["scenario"]
        )
    ]
    return teams


def _world_detail(group: pd.DataFrame) -> dict[str, Any]:
    first = group.iloc[0]
    return {
        "lengthscale": float(first["lengthscale"]),
        "grid": f"{int(first['height'])}×{int(first['width'])}",
        "prior_cond": float(first["prior_cond"]),
    }


def claims(rows: pd.DataFrame) -> list[dict[str, Any]]:
    """Every method against SSPG in each world of the sweep (lengthscale, grid side), with the
    prior's conditioning in each record's detail, then "in every world"."""
    teams = sensitivity_teams(rows)
    out: list[dict[str, Any]] = []
    for method in dict.fromkeys(teams["method"]):
        if method == "sspg":
            continue
        present = teams[teams["method"] == method]
        modes: list[str | None] = list(input_modes(present)) if learns(method) else [None]
        for own in modes:
            out += outperforms(teams, method, own, "sspg", more_than=0, world=_world_detail)
    return out


# ----------------------------------------------------------------------------- figures


def sensitivity_ratios(teams: pd.DataFrame) -> pd.DataFrame:
    """Per world (lengthscale, grid), robots and method × input: the mean over seeds of each
    seed's mean objective divided by SSPG's in the same world and seed (the same evaluation
    episodes), with the 95% Hall t-interval; and the prior's cond Σ."""
    keys = ["lengthscale", "height", "width", "prior_cond", "n_robots", "scenario"]
    return ratios_to_baseline(teams, keys)


def figures(rows: pd.DataFrame) -> Drawn:
    """Two columns: the lengthscale sweep (at the grid every lengthscale was run on) and the grid
    sweep (at the lengthscale every grid was run on); above, each method's objective over
    SSPG's; below, cond Σ of the prior."""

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
                top.plot(group[x], group["ratio"], label=name, lw=1.5, ms=6, **line_kwargs(style))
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


CHECK = register_check(
    Check(
        name="sensitivity",
        kinds=("evaluate",),
        claims=claims,
        figures=figures,
    )
)
