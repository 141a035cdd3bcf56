"""The `versus_sspg` check (beyond the paper): every method against SSPG, episode by episode.

Every method of a study is evaluated on the same episodes (``suite.seeding.episode_seeds``: the
same start cells for the same seed and episode), so each episode of a method has SSPG's episode
to be divided by. For each method × input × scenario × robot count the claim "METHOD beats SSPG"
is judged on the mean over seeds of each seed's mean per-episode ratio method / SSPG, with its
95% Hall t-interval (coverage checked in ``tests/test_stats.py``), against 1; its detail gives
the IQM of all episodes' ratios, the worst episode, each method's mean objective and the share of
the certified bound each reaches (``optimality_ratio``). Then "in every setting". The report's
tables give the same per setting.
"""

from __future__ import annotations

from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from suite.aggregate import scenarios  # noqa: E402
from suite.labels import REFERENCE, input_modes, label_of, labels, learns, style_of  # noqa: E402
from suite.stats import CI_LABEL, iqm, mean_ci, verdict_of  # noqa: E402
from suite.study.checks.registry import Check, register_check  # noqa: E402
from suite.study.claims import BEYOND_PREFIX, everywhere, record  # noqa: E402
from suite.study.figures import BASELINE, Drawn  # noqa: E402
from suite.style import point_kwargs  # noqa: E402

#: what identifies one episode: the same for every method of a study
EPISODE = ["scenario", "n_robots", "seed", "episode"]


def episode_ratios(rows: pd.DataFrame) -> pd.DataFrame:
    """One row per method × input × episode: its objective, SSPG's on the same episode, their
    ratio, and each one's share of the episode's certified bound."""
    rows = rows.assign(scenario=scenarios(rows), label=labels(rows))
    agg = {"objective": ("objective", "first")}
    if "optimality_ratio" in rows:
        agg["optimality_ratio"] = ("optimality_ratio", "first")
    teams = (
        rows.groupby(["method", "label", "obs_mode", *EPISODE], dropna=False)
        .agg(**agg)
        .reset_index()
    )
    teams.loc[~teams["method"].map(learns), "obs_mode"] = None
    base = teams[teams["method"] == REFERENCE].set_index(EPISODE)
    others = teams[teams["method"] != REFERENCE].copy()
    if base.empty or others.empty:
        return others.iloc[0:0]
    joined = others.join(base[list(agg)].add_suffix("_sspg"), on=EPISODE)
    joined = joined.dropna(subset=["objective_sspg"])
    joined["ratio"] = joined["objective"] / joined["objective_sspg"]
    return joined


def setting_table(ratios: pd.DataFrame) -> pd.DataFrame:
    """Per method × input × scenario × robots: the mean over seeds of each seed's mean ratio with
    its Hall interval, the IQM of all episodes' ratios, the worst episode, the mean objectives
    and the shares of the bound."""
    out = []
    keys = ["label", "method", "obs_mode", "scenario", "n_robots"]
    for key, group in ratios.groupby(keys, dropna=False, sort=False):
        per_seed = group.groupby("seed")["ratio"].mean().to_numpy()
        point, low, high = mean_ci(per_seed)
        entry = dict(zip(keys, key))
        entry.update(
            ratio=point,
            ci_low=low,
            ci_high=high,
            iqm_ratio=iqm(group["ratio"].to_numpy()),
            worst_episode=float(group["ratio"].min()),
            objective=float(group["objective"].mean()),
            objective_sspg=float(group["objective_sspg"].mean()),
            seeds=len(per_seed),
            episodes=len(group),
        )
        if "optimality_ratio" in group:
            entry["bound_share"] = float(group["optimality_ratio"].mean())
            entry["bound_share_sspg"] = float(group["optimality_ratio_sspg"].mean())
        out.append(entry)
    return pd.DataFrame(out)


# ------------------------------------------------------------------------------ claims
def claims(rows: pd.DataFrame) -> list[dict[str, Any]]:
    table = setting_table(episode_ratios(rows))
    out: list[dict[str, Any]] = []
    for method in dict.fromkeys(table["method"]) if len(table) else []:
        present = table[table["method"] == method]
        modes: list[Any] = list(input_modes(present)) if learns(method) else [None]
        for mode in modes:
            mine = present if mode is None else present[present["obs_mode"] == mode]
            label = label_of(method, mode)
            settings = []
            for r in mine.sort_values(["scenario", "n_robots"]).itertuples():
                detail = {
                    "input": mode,
                    "scenario": r.scenario,
                    "n_robots": int(r.n_robots),
                    "seeds": int(r.seeds),
                    "episodes": int(r.episodes),
                    "ci_low": r.ci_low,
                    "ci_high": r.ci_high,
                    "interval": CI_LABEL,
                    "iqm_episode_ratio": r.iqm_ratio,
                    "worst_episode_ratio": r.worst_episode,
                    "method": r.objective,
                    "baseline": r.objective_sspg,
                }
                if "bound_share" in mine:
                    detail |= {"bound_share": r.bound_share, "bound_share_sspg": r.bound_share_sspg}
                settings.append(
                    record(
                        f"{BEYOND_PREFIX}{label} beats {BASELINE} episode by episode "
                        f"({r.scenario}, {int(r.n_robots)} robots)",
                        f"mean over seeds of each seed's mean per-episode ratio {label} / "
                        f"{BASELINE} (the same episodes)",
                        r.ratio,
                        1.0,
                        verdict_of(r.ci_low, r.ci_high, 1.0),
                        **detail,
                    )
                )
            out += settings
            if settings:
                out.append(
                    everywhere(
                        f"{BEYOND_PREFIX}{label} beats {BASELINE} episode by episode in every "
                        "setting",
                        "settings (scenario × robots) where the ratio's interval lies above 1",
                        [s["verdict"] for s in settings],
                        input=mode,
                    )
                )
    return out


# ----------------------------------------------------------------------------- figures
def figures(rows: pd.DataFrame) -> Drawn:
    """Per scenario: each method's per-episode ratios over SSPG's against the robot count (the
    episodes as faint points, the mean over seeds with its interval as a marker and bar)."""
    ratios = episode_ratios(rows)
    table = setting_table(ratios)
    scenario_names = list(dict.fromkeys(table["scenario"]))
    order = list(dict.fromkeys(table["label"]))
    fig, axes = plt.subplots(
        1, len(scenario_names), figsize=(6.2 * len(scenario_names) + 2.6, 4.8), squeeze=False
    )
    counts = sorted(int(n) for n in table["n_robots"].unique())
    step = 0.3 * min(np.diff(counts)) / max(len(order), 1) if len(counts) > 1 else 0.15
    for ax, scenario in zip(axes[0], scenario_names):
        for k, label in enumerate(order):
            style = style_of(label)
            shift = (k - (len(order) - 1) / 2) * step
            episodes = ratios[(ratios["label"] == label) & (ratios["scenario"] == scenario)]
            ax.scatter(
                episodes["n_robots"] + shift, episodes["ratio"], s=6, color=style.color, alpha=0.25
            )
            sub = table[(table["label"] == label) & (table["scenario"] == scenario)]
            sub = sub.sort_values("n_robots")
            ax.errorbar(
                sub["n_robots"] + shift,
                sub["ratio"],
                yerr=[sub["ratio"] - sub["ci_low"], sub["ci_high"] - sub["ratio"]],
                capsize=3,
                ms=7,
                elinewidth=1.2,
                label=label,
                **point_kwargs(style),
            )
        ax.axhline(1.0, color="0.35", ls=(0, (6, 3)), lw=1.2, label=f"{BASELINE} (= 1)")
        ax.set_xticks(counts)
        ax.set_xlabel("robots")
        ax.set_ylabel(f"team objective / {BASELINE}'s, same episode")
        ax.set_title(scenario, fontsize=10)
    axes[0, -1].legend(fontsize=8, loc="center left", bbox_to_anchor=(1.02, 0.5))
    fig.suptitle(
        f"Episode by episode against {BASELINE} (beyond the paper)\npoints: episodes; markers: "
        f"the mean over {int(table['seeds'].max())} seeds of each seed's mean; bars: {CI_LABEL}",
        fontsize=10,
    )
    fig.tight_layout()
    return [(fig, "versus_sspg")]


def tables(rows: pd.DataFrame) -> list[tuple[str, pd.DataFrame]]:
    """Per setting, shown to 3 significant figures: the ratio with its interval, the IQM of the
    episodes' ratios, the worst episode, the objectives and the shares of the bound."""
    from suite.study.tables import number

    table = setting_table(episode_ratios(rows))
    shown = pd.DataFrame(
        {
            "method": table["label"],
            "scenario": table["scenario"],
            "robots": table["n_robots"].astype(int),
            "× SSPG, seed mean [95% interval]": [
                f"{number(r)} [{number(lo)}, {number(hi)}]"
                for r, lo, hi in zip(table["ratio"], table["ci_low"], table["ci_high"])
            ],
            "IQM of episodes": table["iqm_ratio"].map(number),
            "worst episode": table["worst_episode"].map(number),
            "objective (nats)": table["objective"].map(number),
            "SSPG's": table["objective_sspg"].map(number),
            "seeds × episodes": [
                f"{s} × {e // s}" for s, e in zip(table["seeds"], table["episodes"])
            ],
        }
    )
    if "bound_share" in table:
        shown["share of the bound"] = table["bound_share"].map(number)
        shown["SSPG's share"] = table["bound_share_sspg"].map(number)
    return [("Each method against SSPG on the same episodes", shown)]


CHECK = register_check(
    Check(
        name="versus_sspg",
        kinds=("evaluate",),
        claims=claims,
        figures=figures,
        tables=tables,
    )
)
