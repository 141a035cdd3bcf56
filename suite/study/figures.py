"""The machinery every check's figures share: how they are saved, and the pieces several use.

Across seeds every figure shows the mean over seeds (each seed's mean over its episodes) with
``suite.stats.mean_ci`` (Hall's skewness-corrected t-interval, 95%, coverage checked by simulation
in ``tests/test_stats.py``). Learners are labelled with the input they had: "MF-LSTM-DQN (paper
input)" (own cell, budget left, mean action) or "MF-LSTM-DQN (with uncertainty patches)" (also the
local posterior-uncertainty and visited patches, our extension). Every label is drawn in the same
style (colour, marker, line style) in every figure: ``suite.labels.style_of``. Each check's own
figures are in its module of ``suite.study.checks``.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import seaborn as sns  # noqa: E402

from suite.io import atomic_path  # noqa: E402
from suite.labels import reference_label  # noqa: E402
from suite.stats import mean_ci  # noqa: E402
from suite.style import DPI  # noqa: E402

sns.set_theme(style="whitegrid", context="notebook")

#: what figures normalise by and compare against: the reference method's label (SSPG)
BASELINE = reference_label()
BOOT_LABEL = "95% stratified-bootstrap interval (seeds resampled within each robot count)"
#: a check's figures: (figure, file name without suffix)
Drawn = list[tuple[plt.Figure, str]]

__all__ = ["BASELINE", "BOOT_LABEL", "Drawn", "write_figures"]


def write_figures(drawn: Drawn, out: Path) -> list[Path]:
    """Save each figure into ``out`` as PNG (``suite.style.DPI``) and PDF; returns the PNGs."""
    out.mkdir(parents=True, exist_ok=True)
    pngs = []
    for fig, name in drawn:
        png = out / f"{name}.png"
        # "tight": legends placed beside the axes are kept, not cut at the figure's edge; each
        # file written whole or not at all (a full disk leaves the previous figure)
        with atomic_path(png, suffix=".png") as tmp:
            fig.savefig(tmp, dpi=DPI, bbox_inches="tight", pad_inches=0.1)
        with atomic_path(out / f"{name}.pdf", suffix=".pdf") as tmp:
            fig.savefig(tmp, bbox_inches="tight", pad_inches=0.1)
        pngs.append(png)
    plt.close("all")
    return pngs


def scenario_order(teams: pd.DataFrame) -> list[str]:
    return sorted(teams["scenario"].unique(), key=lambda s: (s.startswith("team"), s))[::-1]


def wrap_ticks(ax: plt.Axes, order: list[str]) -> None:
    """Category labels on two lines: the method, then its input."""
    ax.set_xticks(range(len(order)))
    ax.set_xticklabels([textwrap.fill(lab.replace(" (", "\n("), 16) for lab in order], fontsize=8)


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
