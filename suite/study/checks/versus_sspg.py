"""The `versus_sspg` check (beyond the paper): every method against SSPG, episode by episode.

Every method of a study is evaluated on the same episodes (``suite.seeding.episode_seeds``: the
same start cells for the same seed and episode), so each episode of a method has SSPG's episode
to be divided by. For each method × input × scenario × robot count the claim "METHOD beats SSPG"
is judged on the mean over seeds of each seed's mean per-episode ratio method / SSPG, with its
95% Hall t-interval (coverage checked in ``tests/test_stats.py``), against 1; its detail gives
the IQM of all episodes' ratios, the worst episode, each method's mean objective and the share of
the certified bound each reaches (``optimality_ratio``). Then "in every setting"; a learner is
also judged against the target of 1.10× SSPG.

**Decodings.** Where a study decodes every method also as the best of the 8 symmetric images of
each start (``decodings``, ``suite.methods.symmetry``), a method so decoded is divided by SSPG so
decoded, so that a margin is what the method learned, not what the selection added; SSPG's own
best of 8 is divided by the single SSPG.

**The gap closed.** Each episode's best known objective is the best any row of the study reached
on it (the ``search`` method's, the rollout from the 8 symmetric images, among them). A method closes the share
Σ (method − SSPG) / Σ (best known − SSPG) of SSPG's gap over a seed's episodes (the plain SSPG);
the table gives its mean over seeds with the interval, beside the ratio, the share of the
certified bound and the seconds each episode takes to decide.
"""

from __future__ import annotations

from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from suite.aggregate import scenarios  # noqa: E402
from suite.labels import REFERENCE, label_of, labels, learns, style_of  # noqa: E402
from suite.methods.symmetry import DECODING_LABEL  # noqa: E402
from suite.stats import CI_LABEL, iqm, mean_ci, verdict_of  # noqa: E402
from suite.study.checks.certified import bound_tables, split  # noqa: E402
from suite.study.checks.registry import Check, register_check  # noqa: E402
from suite.study.claims import BEYOND_PREFIX, everywhere, record  # noqa: E402
from suite.study.figures import BASELINE, Drawn  # noqa: E402
from suite.style import point_kwargs  # noqa: E402

#: what identifies one episode: the same for every method of a study
EPISODE = ["scenario", "n_robots", "seed", "episode"]
#: the learners' target against SSPG (issue 31): 1.10× its objective, episode by episode
TARGET = 1.10


def episode_ratios(rows: pd.DataFrame) -> pd.DataFrame:
    """One row per method × input × decoding × episode: its objective; SSPG's on the same
    episode decoded alike (``objective_base``: the single SSPG for SSPG's own best of 8) and
    their ratio; the plain SSPG's (``objective_sspg``); the episode's best known objective, the
    best any row of the study reached on it (the ``search`` method's among them), and the share
    of SSPG's gap to it the method closes; each one's share of the certified bound; its
    seconds."""
    rows = split(rows)[0]  # the certified bounds' own rows hold no objective
    rows = rows.assign(scenario=scenarios(rows), label=labels(rows))
    rows["decoding"] = rows["decoding"].fillna("single") if "decoding" in rows else "single"
    agg = {"objective": ("objective", "first")}
    if "optimality_ratio" in rows:
        agg["optimality_ratio"] = ("optimality_ratio", "first")
    if "episode_seconds" in rows:
        agg["seconds"] = ("episode_seconds", "first")
    teams = (
        rows.groupby(["method", "label", "obs_mode", "decoding", *EPISODE], dropna=False)
        .agg(**agg)
        .reset_index()
    )
    teams.loc[~teams["method"].map(learns), "obs_mode"] = None
    teams["best_known"] = teams.groupby(EPISODE)["objective"].transform("max")
    reference = teams[teams["method"] == REFERENCE]
    single = reference[reference["decoding"] == "single"]
    plain = (teams["method"] == REFERENCE) & (teams["decoding"] == "single")
    others = teams[~plain].copy()
    if single.empty or others.empty:
        return others.iloc[0:0]
    values = [k for k in agg if k != "seconds"]
    joined = others.join(single.set_index(EPISODE)[values].add_suffix("_sspg"), on=EPISODE)
    same = reference.set_index([*EPISODE, "decoding"])["objective"].rename("objective_base")
    joined = joined.join(same, on=[*EPISODE, "decoding"])
    own = joined["method"] == REFERENCE  # SSPG's best of 8 against the single SSPG
    joined.loc[own, "objective_base"] = joined.loc[own, "objective_sspg"]
    joined["baseline"] = np.where(
        own | (joined["decoding"] == "single"),
        BASELINE,
        joined["decoding"].map(lambda d: f"{label_of(REFERENCE)}, {DECODING_LABEL.get(d, d)}"),
    )
    joined = joined.dropna(subset=["objective_sspg", "objective_base"])
    joined["ratio"] = joined["objective"] / joined["objective_base"]
    joined["gain"] = joined["objective"] - joined["objective_sspg"]
    joined["gap"] = joined["best_known"] - joined["objective_sspg"]
    return joined


def gap_closed(group: pd.DataFrame) -> np.ndarray:
    """Each seed's share of the gap from SSPG to the best known plan that a method closes over
    its episodes, Σ (method − SSPG) / Σ (best known − SSPG) (NaN where SSPG is the best known on
    every episode of a seed)."""
    sums = group.groupby("seed")[["gain", "gap"]].sum()
    return (sums["gain"] / sums["gap"].where(sums["gap"] > 0)).to_numpy()


def setting_table(ratios: pd.DataFrame) -> pd.DataFrame:
    """Per label × scenario × robots: the mean over seeds of each seed's mean ratio with its Hall
    interval, the IQM of all episodes' ratios, the worst episode, the mean objectives, the gap
    closed (mean over seeds, with its interval), the shares of the bound and the seconds an
    episode takes to decide."""
    out = []
    keys = ["label", "method", "obs_mode", "decoding", "baseline", "scenario", "n_robots"]
    for key, group in ratios.groupby(keys, dropna=False, sort=False):
        per_seed = group.groupby("seed")["ratio"].mean().to_numpy()
        point, low, high = mean_ci(per_seed)
        closed = gap_closed(group)
        closed = closed[np.isfinite(closed)]
        gap, gap_low, gap_high = mean_ci(closed) if len(closed) else (np.nan,) * 3
        entry = dict(zip(keys, key))
        entry.update(
            ratio=point,
            ci_low=low,
            ci_high=high,
            iqm_ratio=iqm(group["ratio"].to_numpy()),
            worst_episode=float(group["ratio"].min()),
            objective=float(group["objective"].mean()),
            objective_sspg=float(group["objective_base"].mean()),
            best_known=float(group["best_known"].mean()),
            gap_closed=gap,
            gap_low=gap_low,
            gap_high=gap_high,
            seeds=len(per_seed),
            episodes=len(group),
        )
        if "seconds" in group:
            entry["seconds"] = float(group["seconds"].mean())
        if "optimality_ratio" in group:
            entry["bound_share"] = float(group["optimality_ratio"].mean())
            entry["bound_share_sspg"] = float(group["optimality_ratio_sspg"].mean())
        out.append(entry)
    return pd.DataFrame(out)


# ------------------------------------------------------------------------------ claims
def claims(rows: pd.DataFrame) -> list[dict[str, Any]]:
    """Per label (method × input × decoding): "beats SSPG episode by episode" in each setting and
    in every setting, SSPG decoded alike; for a learner also the target, 1.10× SSPG's."""
    table = setting_table(episode_ratios(rows))
    out: list[dict[str, Any]] = []
    for label in dict.fromkeys(table["label"]) if len(table) else []:
        mine = table[table["label"] == label].sort_values(["scenario", "n_robots"])
        first = mine.iloc[0]
        mode = None if pd.isna(first["obs_mode"]) else first["obs_mode"]
        base = first["baseline"]
        targets = [1.0, TARGET] if learns(first["method"]) else [1.0]
        for threshold in targets:
            verb = "beats" if threshold == 1.0 else f"reaches {threshold:.2f}×"
            settings = []
            for r in mine.itertuples():
                detail = {
                    "input": mode,
                    "decoding": r.decoding,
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
                    "best_known": r.best_known,
                    "gap_closed": r.gap_closed,
                    "gap_closed_ci": [r.gap_low, r.gap_high],
                }
                if "seconds" in mine:
                    detail["seconds_per_episode"] = r.seconds
                if "bound_share" in mine:
                    detail |= {"bound_share": r.bound_share, "bound_share_sspg": r.bound_share_sspg}
                settings.append(
                    record(
                        f"{BEYOND_PREFIX}{label} {verb} {base} episode by episode "
                        f"({r.scenario}, {int(r.n_robots)} robots)",
                        f"mean over seeds of each seed's mean per-episode ratio {label} / "
                        f"{base} (the same episodes)",
                        r.ratio,
                        threshold,
                        verdict_of(r.ci_low, r.ci_high, threshold),
                        **detail,
                    )
                )
            out += settings
            out.append(
                everywhere(
                    f"{BEYOND_PREFIX}{label} {verb} {base} episode by episode in every setting",
                    f"settings (scenario × robots) where the ratio's interval lies above "
                    f"{threshold:g}",
                    [s["verdict"] for s in settings],
                    input=mode,
                )
            )
    return out + search_claims(rows)


#: the offline search whose plans a planner that ``targets_search`` is judged against
SEARCH = "search"


def search_claims(rows: pd.DataFrame) -> list[dict[str, Any]]:
    """For a method that declares ``targets_search`` (a planner that aims past the search's
    plans, ``learned_rollout``): "METHOD beats the search episode by episode", per setting and in
    every setting, on the mean over seeds of each seed's mean per-episode ratio method / search
    (both decoded once) with its Hall interval."""
    from suite.methods import METHODS

    aiming = [
        m for m in dict.fromkeys(rows["method"]) if getattr(METHODS.get(m), "targets_search", False)
    ]
    if not aiming or SEARCH not in set(rows["method"]):
        return []
    rows = rows.assign(scenario=scenarios(rows), label=labels(rows))
    if "decoding" in rows:
        rows = rows[rows["decoding"].fillna("single") == "single"]
    teams = rows.groupby(["method", "label", *EPISODE])["objective"].first().reset_index()
    search = teams[teams["method"] == SEARCH].set_index(EPISODE)["objective"].rename("search")
    them = label_of(SEARCH)
    out: list[dict[str, Any]] = []
    for method in aiming:
        mine = teams[teams["method"] == method].join(search, on=EPISODE).dropna(subset=["search"])
        mine["ratio"] = mine["objective"] / mine["search"]
        for label, group in mine.groupby("label", sort=False):
            settings = []
            for (scenario, n), setting in group.groupby(["scenario", "n_robots"]):
                per_seed = setting.groupby("seed")["ratio"].mean().to_numpy()
                point, low, high = mean_ci(per_seed)
                settings.append(
                    record(
                        f"{BEYOND_PREFIX}{label} beats {them} episode by episode "
                        f"({scenario}, {int(n)} robots)",
                        f"mean over seeds of each seed's mean per-episode ratio {label} / {them} "
                        "(the same episodes, both decoded once)",
                        point,
                        1.0,
                        verdict_of(low, high, 1.0),
                        scenario=scenario,
                        n_robots=int(n),
                        seeds=len(per_seed),
                        episodes=len(setting),
                        ci_low=low,
                        ci_high=high,
                        interval=CI_LABEL,
                        worst_episode_ratio=float(setting["ratio"].min()),
                        method=float(setting["objective"].mean()),
                        baseline=float(setting["search"].mean()),
                    )
                )
            out += settings
            out.append(
                everywhere(
                    f"{BEYOND_PREFIX}{label} beats {them} episode by episode in every setting",
                    "settings (scenario × robots) where the ratio's interval lies above 1",
                    [s["verdict"] for s in settings],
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
    rows_of_legend = -(-(len(order) + 1) // 2)  # the legend below the panels, two columns
    fig, axes = plt.subplots(
        1,
        len(scenario_names),
        figsize=(max(6.2 * len(scenario_names), 14.5), 5.2 + 0.24 * rows_of_legend),
        squeeze=False,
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
    handles, names = axes[0, -1].get_legend_handles_labels()
    fig.legend(handles, names, fontsize=8, loc="lower center", ncol=2, frameon=False)
    fig.suptitle(
        f"Episode by episode against {BASELINE} (beyond the paper)\npoints: episodes; markers: "
        f"the mean over {int(table['seeds'].max())} seeds of each seed's mean; bars: {CI_LABEL}",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0.24 * rows_of_legend / fig.get_size_inches()[1], 1, 1))
    return [(fig, "versus_sspg")]


def tables(rows: pd.DataFrame) -> list[tuple[str, pd.DataFrame]]:
    """Per setting, shown to 3 significant figures: the ratio with its interval, the IQM of the
    episodes' ratios, the worst episode, the objectives, the best known and the gap closed, the
    shares of the bound and the seconds per episode."""
    from suite.study.tables import number

    table = setting_table(episode_ratios(rows))
    shown = pd.DataFrame(
        {
            "method": table["label"],
            "scenario": table["scenario"],
            "robots": table["n_robots"].astype(int),
            "against": table["baseline"],
            "× it, seed mean [95% interval]": [
                f"{number(r)} [{number(lo)}, {number(hi)}]"
                for r, lo, hi in zip(table["ratio"], table["ci_low"], table["ci_high"])
            ],
            "IQM of episodes": table["iqm_ratio"].map(number),
            "worst episode": table["worst_episode"].map(number),
            "objective (nats)": table["objective"].map(number),
            "its objective": table["objective_sspg"].map(number),
            "best known": table["best_known"].map(number),
            "gap to best known closed [95% interval]": [
                "—" if not np.isfinite(g) else f"{number(g)} [{number(lo)}, {number(hi)}]"
                for g, lo, hi in zip(table["gap_closed"], table["gap_low"], table["gap_high"])
            ],
            "seeds × episodes": [
                f"{s} × {e // s}" for s, e in zip(table["seeds"], table["episodes"])
            ],
        }
    )
    if "bound_share" in table:
        shown["share of the bound"] = table["bound_share"].map(number)
        shown["SSPG's share"] = table["bound_share_sspg"].map(number)
    if "seconds" in table:
        shown["seconds per episode"] = table["seconds"].map(number)
    played, certified = split(rows)
    return [
        (
            "Each method against SSPG on the same episodes (decoded alike), and the share of the "
            "gap from SSPG to the episode's best known plan it closes",
            shown,
        )
    ] + bound_tables(played, certified)


CHECK = register_check(
    Check(
        name="versus_sspg",
        kinds=("evaluate",),
        claims=claims,
        figures=figures,
        tables=tables,
    )
)
