"""The `objectives` check: every method's team objective on one world (the regression study).

Its claims (``claims``: rows → records of ``claims.json``) and its figures (``figures``: rows →
named figures), registered as check ``objectives`` (``suite.study.checks``).
"""

from __future__ import annotations

from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from suite.aggregate import (  # noqa: E402
    seed_table,
    team_table,
)
from suite.labels import (  # noqa: E402
    label_order,
    learns,
    style_of,
)
from suite.stats import (  # noqa: E402
    CI_LABEL,
    diff_ci,
    verdict_of,
)
from suite.study.checks.registry import Check, register_check  # noqa: E402
from suite.study.claims import (  # noqa: E402
    per_seed,
    record,
)
from suite.study.figures import (  # noqa: E402
    Drawn,
    wrap_ticks,
)
from suite.style import point_kwargs  # noqa: E402

# ------------------------------------------------------------------------------ claims


def claims(rows: pd.DataFrame) -> list[dict[str, Any]]:
    teams = team_table(rows)
    rw = per_seed(teams[teams["method"] == "rw"])
    out = []
    table = seed_table(teams, ["label", "method", "obs_mode"])
    for r in table.itertuples():
        if r.method == "rw" or rw.empty:
            continue
        mine = per_seed(teams[teams["label"] == r.label])
        d, lo, hi = diff_ci(mine.to_numpy(), rw.to_numpy())
        out.append(
            record(
                f"{r.label} collects more than RW",
                f"mean team objective over seeds, {r.label} − RW (nats)",
                d,
                0.0,
                verdict_of(lo, hi, 0.0),
                input=r.obs_mode if learns(r.method) else None,
                objective=r.objective,
                objective_ci=[r.ci_low, r.ci_high],
                rw=float(rw.mean()),
                ci_low=lo,
                ci_high=hi,
                interval="95% Welch t-interval over seeds",
            )
        )
    return out


# ----------------------------------------------------------------------------- figures


def figures(rows: pd.DataFrame) -> Drawn:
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
            **point_kwargs(style),
        )
    ax.set_xlabel("")
    wrap_ticks(ax, list(table["label"]))
    ax.set_ylabel("team objective (nats)")
    ax.set_title(f"mean over seeds, {CI_LABEL}", fontsize=10)
    fig.tight_layout()
    return [(fig, "objective")]


CHECK = register_check(
    Check(
        name="objectives",
        kinds=("evaluate",),
        claims=claims,
        figures=figures,
    )
)
