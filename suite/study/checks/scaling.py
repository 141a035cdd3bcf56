"""The `scaling` check: Fig. 3: MF-LSTM-DQN's training time per episode against the number of robots.

Its claims (``claims``: rows → records of ``claims.json``) and its figures (``figures``: rows →
named figures), registered as check ``scaling`` (``suite.study.checks``).
"""

from __future__ import annotations

from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from suite.aggregate import (  # noqa: E402
    quadratic_share,
    seed_table,
)
from suite.labels import (  # noqa: E402
    input_modes,
    label_of,
    style_of,
)
from suite.stats import (  # noqa: E402
    CI_LABEL,
)
from suite.study.checks.registry import Check, register_check  # noqa: E402
from suite.study.claims import (  # noqa: E402
    learner_modes,
    record,
)
from suite.study.figures import (  # noqa: E402
    Drawn,
)
from suite.style import point_kwargs  # noqa: E402

# ------------------------------------------------------------------------------ claims


#: Fig. 3's "approximately linear, a favorable scalability result": the quadratic term makes at
#: most this share of the rise. The claim is one of scalability (the cost grows no faster than a
#: line, O(n)), so the test is one-sided, as Fig. 2's "comparable to SSPG" (≥ 90% of it) is: a
#: curve that bends below a line (each robot costs a little less in a larger team) meets it, one
#: that bends above it by more than this share does not. Which way the curve bends is reported
#: beside the verdict (``shape``).
QUADRATIC_LIMIT = 0.2


def scaling_verdict(q_low: float, q_high: float, fewest_seeds: int) -> str:
    """Fig. 3's verdict from the quadratic share's interval: confirmed if it lies wholly below
    ``QUADRATIC_LIMIT``, refuted if wholly above, inconclusive otherwise or with < 3 seeds per
    robot count (a NaN interval, from too few points for the fit, meets neither side)."""
    if fewest_seeds < 3:
        return "inconclusive"
    if q_high < QUADRATIC_LIMIT:
        return "confirmed"
    if q_low > QUADRATIC_LIMIT:
        return "refuted"
    return "inconclusive"


def curve_shape(q_low: float, q_high: float) -> str:
    """Which way the fitted curve bends, from the quadratic share's interval (0: a line)."""
    if q_high < 0:
        return "bends below a line (sub-linear: a robot costs less in a larger team)"
    if q_low > 0:
        return "bends above a line (super-linear: a robot costs more in a larger team)"
    return "no bend either way that the interval can tell from a line"


def claims(rows: pd.DataFrame) -> list[dict[str, Any]]:
    out = []
    for mode in learner_modes(rows):
        sub = rows[rows["obs_mode"] == mode]
        x = sub["n_robots"].to_numpy(float)
        y = sub["seconds_per_episode"].to_numpy(float)
        fit = quadratic_share(x, y)
        fewest = int(sub.groupby("n_robots")["seed"].nunique().min())
        verdict = scaling_verdict(fit["q_low"], fit["q_high"], fewest)
        out.append(
            record(
                f"Training time per episode of {label_of('mf_lstm_dqn', mode)} grows linearly "
                "with the number of robots",
                "share of the fitted rise made by the quadratic term of a least-squares "
                "a + b·n + c·n² over seed-level points (0: a line, 1: a parabola)",
                fit["q"],
                QUADRATIC_LIMIT,
                verdict,
                input=mode,
                ci_low=fit["q_low"],
                ci_high=fit["q_high"],
                interval="95% t-interval (delta method, n − 3 dof)",
                rule=f"confirmed if the interval lies wholly below {QUADRATIC_LIMIT} (the cost grows "
                f"no faster than a line), refuted if it lies wholly above, with ≥ 3 seeds per "
                "robot count",
                shape=curve_shape(fit["q_low"], fit["q_high"]),
                seeds_per_robot_count=fewest,
                slope_s_per_robot=fit["slope"],
                intercept_s=fit["intercept"],
                r2_of_line=fit["r2"],
                robots=sorted(int(n) for n in set(x)),
            )
        )
    return out


# ----------------------------------------------------------------------------- figures


def figures(rows: pd.DataFrame) -> Drawn:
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
            **point_kwargs(style),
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


CHECK = register_check(
    Check(
        name="scaling",
        kinds=("scaling",),
        claims=claims,
        figures=figures,
    )
)
