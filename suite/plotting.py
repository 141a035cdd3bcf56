"""Residual uncertainty maps with the robots' paths (the study's Fig. 2 and ``evaluate --figure``).

The variance is a light grey scale (white: known, dark grey: unknown) so that the paths, drawn in
the Okabe–Ito colours with a thin dark outline, stand out over it; each path starts at a circle and
ends at a square, and the legend says so.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.patheffects as pe  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import seaborn as sns  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from suite.aggregate import residual_variance  # noqa: E402
from suite.env import EnvConfig  # noqa: E402
from suite.io import atomic_path  # noqa: E402
from suite.labels import label_of  # noqa: E402
from suite.schema import config_from_row  # noqa: E402
from suite.style import DPI, PATH_COLORS  # noqa: E402

#: white (variance 0) to mid-dark grey (the prior variance): light enough for coloured paths
VARIANCE_CMAP = ListedColormap(plt.get_cmap("Greys")(np.linspace(0.0, 0.62, 256)), "variance")
_OUTLINE = [pe.Stroke(linewidth=3.2, foreground="#1a1a1a"), pe.Normal()]


def path_legend_handles() -> list[Line2D]:
    """Proxy artists for the legend: what the start and end markers are."""
    common: dict[str, Any] = {"ls": "none", "mec": "#1a1a1a", "mew": 1.0, "ms": 7}
    return [
        Line2D([], [], marker="o", mfc="white", label="start", **common),
        Line2D([], [], marker="s", mfc="#1a1a1a", label="end", **common),
    ]


def add_path_legend(fig: plt.Figure, title: str) -> None:
    """The figure-wide legend of the start and end markers, below the panels."""
    fig.legend(
        handles=path_legend_handles(),
        loc="lower center",
        ncol=2,
        fontsize=9,
        frameon=False,
        title=title,
        title_fontsize=9,
    )


def plot_residual_uncertainty(
    config: EnvConfig,
    paths: Sequence[Sequence[Sequence[int]]],
    ax: plt.Axes | None = None,
    title: str | None = None,
    colorbar: bool = True,
    legend: bool = False,
) -> plt.Axes:
    """Heat map of the residual posterior variance with each robot's path drawn over it: a circle
    at its start, a square at its end (``legend`` puts that in a legend on ``ax``)."""
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 4.5))
    variance = residual_variance(config, paths)
    sns.heatmap(
        variance,
        ax=ax,
        cmap=VARIANCE_CMAP,
        vmin=0.0,
        vmax=config.variance * (1 + config.nugget),
        square=True,
        cbar=colorbar,
        cbar_kws={"label": "posterior variance"},
        xticklabels=False,
        yticklabels=False,
    )
    for i, path in enumerate(paths):
        color = PATH_COLORS[i % len(PATH_COLORS)]
        ls = "-" if i < len(PATH_COLORS) else "--"  # an eighth robot on: the colours again, dashed
        rows = np.array([p[0] for p in path]) + 0.5
        cols = np.array([p[1] for p in path]) + 0.5
        ax.plot(cols, rows, ls=ls, color=color, lw=2.0, path_effects=_OUTLINE, zorder=3)
        ax.plot(cols[0], rows[0], "o", mfc="white", mec=color, ms=7, mew=2.0, zorder=4)
        ax.plot(cols[-1], rows[-1], "s", mfc=color, mec="#1a1a1a", ms=6, mew=1.0, zorder=4)
    for spine in ax.spines.values():  # the grid's edge, where the map is white
        spine.set_visible(True)
        spine.set_color("0.4")
    if title:
        ax.set_title(title)
    if legend:
        ax.legend(handles=path_legend_handles(), loc="upper right", fontsize=7, framealpha=0.9)
    return ax


def save_residual_uncertainty(
    rows: pd.DataFrame, path: str | os.PathLike, episode: int = 0
) -> list[Path]:
    """One panel per method in ``rows``: the residual uncertainty after ``episode``. Writes
    ``path`` and, beside it, the same figure as PNG and PDF; returns the files written."""
    mode = rows["obs_mode"] if "obs_mode" in rows else pd.Series(None, index=rows.index)
    keys = list(dict.fromkeys(zip(rows["method"], mode)))
    fig, axes = plt.subplots(1, len(keys), figsize=(5 * len(keys), 4.9), squeeze=False)
    for ax, (method, obs_mode) in zip(axes[0], keys):
        group = rows[(rows["method"] == method) & (rows["episode"] == episode)]
        if "obs_mode" in rows:
            group = group[group["obs_mode"] == obs_mode]
        group = group.sort_values("robot")
        first = group.iloc[0]
        config = config_from_row(first)
        paths = [json.loads(p) for p in group["path"]]
        title = f"{label_of(method, obs_mode)}: objective {first['objective']:.2f} nats"
        plot_residual_uncertainty(config, paths, ax=ax, title=title)
        ax.title.set_fontsize(10)
    add_path_legend(fig, f"each robot's path (episode {episode})")
    fig.suptitle(
        f"residual uncertainty: {config.height}×{config.width}, {config.n_robots} robots, "
        f"{config.budget_moves} move{'s' if config.budget_moves != 1 else ''}\nℓ = {config.lengthscale:g}, nugget = {config.nugget:g}",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    written = figure_files(path)
    for target in written:  # each file whole or not at all
        with atomic_path(target, suffix=target.suffix) as tmp:
            fig.savefig(tmp, dpi=DPI)
    plt.close(fig)
    return written


def figure_files(path: str | os.PathLike) -> list[Path]:
    """The files ``save_residual_uncertainty(rows, path)`` writes: ``path``, then its PNG and PDF
    siblings (those ``path`` is not)."""
    target = Path(path)
    siblings = [target.with_suffix(s) for s in (".png", ".pdf") if target.suffix.lower() != s]
    return [target, *siblings]
