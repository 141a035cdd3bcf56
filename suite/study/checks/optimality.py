"""The `optimality` check (beyond the paper): every method and every bound against each episode's
proven optimum.

The ``exact`` method's rows hold each episode's optimum (``objective``, with ``proven``), found by
branch and bound (``suite.exact``); every other method played the same episodes (the same start
cells for the same seed and episode), so each of its episodes divides by the optimum. Per method ×
input × world: the mean over seeds of each seed's mean ratio to the optimum with its 95% Hall
t-interval, the worst episode; per world, each certified bound (the block bound of every row,
``upper_bound``) over the optimum.

Claims, each judged on data:

- the optimum is proven on every episode, and no method's episode scores above it (both can
  fail: an unproven search, or a bug in the solver);
- SSPG reaches at least 1 − 1/e of the optimum on every episode (no theorem promises this to a
  planner of sequential moves on walks: it is a measured fact or not);
- the rollout planner is within 5% of the optimum on average (the interval of its mean ratio
  above 0.95), per world and in every world;
- the certified bound is within 1.10× of the optimum on average (the optimum's mean share of the
  bound, its interval above 1 / 1.10), per world and in every world.
"""

from __future__ import annotations

from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from suite.labels import label_of, labels, learns, style_of  # noqa: E402
from suite.stats import CI_LABEL, mean_ci, verdict_of  # noqa: E402
from suite.study.checks.certified import split  # noqa: E402
from suite.study.checks.registry import Check, register_check  # noqa: E402
from suite.study.claims import BEYOND_PREFIX, everywhere, record  # noqa: E402
from suite.study.figures import Drawn  # noqa: E402
from suite.style import point_kwargs  # noqa: E402

#: the method whose rows hold each episode's optimum
EXACT = "exact"
#: what identifies a world of the study
WORLD = ["height", "width", "n_robots", "budget_moves"]
#: what identifies one episode: the same for every method
EPISODE = [*WORLD, "seed", "episode"]
#: SSPG's floor claimed per episode: 1 − 1/e of the optimum
GREEDY_FLOOR = 1.0 - 1.0 / np.e
#: the rollout planner's claim: within 5% of the optimum on average
ROLLOUT_SHARE = 0.95
#: the bound's target: within 1.10× of the optimum on average
BOUND_TARGET = 1.10
#: slack for "no method above the optimum" (the env's and the solver's arithmetic)
ABOVE_TOL = 1e-7
#: the bounds a row may hold, and how a reader names them
BOUNDS = {
    "upper_bound": "block bound (suite.bounds)",
    "strip_bound": "strip bound (suite.strip_bound)",
    "walk_bound": "walk bound (the solver's root)",
    "best_bound": "best certified bound (the least of the three)",
}
#: the bounds a certify cell's rows hold
CERTIFIED = ["strip_bound", "walk_bound"]


def world_label(h: int, w: int, n: int, moves: int) -> str:
    """How a figure or a claim names a world."""
    return f"{h}×{w}, {n} robots × {moves} moves"


def _tick(world: str) -> str:
    """A world's label on three short lines (grid, robots, moves), so neighbours never touch."""
    return world.replace(", ", "\n").replace(" × ", "\n× ")


def _worlds(frame: pd.DataFrame) -> pd.Series:
    return pd.Series(
        [world_label(*map(int, key)) for key in frame[WORLD].itertuples(index=False)],
        index=frame.index,
    )


def episode_ratios(rows: pd.DataFrame) -> pd.DataFrame:
    """One row per method × input × episode: its objective, the episode's optimum (the
    ``exact`` row's, with ``proven``), their ratio, and each bound's ratio to the optimum."""
    rows, certified = split(rows)
    if not certified.empty:  # each episode's strip and walk bounds, from the certify cells
        found = certified.groupby(EPISODE)[CERTIFIED].min()
        rows = rows.drop(columns=CERTIFIED, errors="ignore").join(found, on=EPISODE)
        rows["best_bound"] = rows[["upper_bound", *CERTIFIED]].min(axis=1, skipna=False)
    rows = rows.assign(label=labels(rows))
    agg: dict[str, tuple[str, str]] = {"objective": ("objective", "first")}
    for column in BOUNDS:
        if column in rows:
            agg[column] = (column, "first")
    teams = rows.groupby(["method", "label", "obs_mode", *EPISODE], dropna=False)
    teams = teams.agg(**agg).reset_index()
    teams.loc[~teams["method"].map(learns), "obs_mode"] = None
    exact = rows[rows["method"] == EXACT]
    if exact.empty:
        return teams.iloc[0:0]
    keep = {"objective": "first", "proven": "first"}
    optimum = exact.groupby(EPISODE).agg(keep).rename(columns={"objective": "optimum"})
    joined = teams.join(optimum, on=EPISODE).dropna(subset=["optimum"])
    joined["ratio"] = joined["objective"] / joined["optimum"]
    for column in BOUNDS:
        if column in joined:
            joined[f"{column}_ratio"] = joined[column] / joined["optimum"]
    joined["world"] = _worlds(joined)
    return joined


def world_order(ratios: pd.DataFrame) -> list[str]:
    """The worlds, smallest first (cells, then robot-moves)."""
    keys = ratios.drop_duplicates("world").assign(
        cells=lambda f: f["height"] * f["width"], moves=lambda f: f["n_robots"] * f["budget_moves"]
    )
    return list(keys.sort_values(["cells", "moves", "n_robots"])["world"])


def setting_table(ratios: pd.DataFrame) -> pd.DataFrame:
    """Per label × world: the mean over seeds of each seed's mean ratio to the optimum, its Hall
    interval, the worst and best episode, the mean objective and optimum."""
    out = []
    for (label, method, world), group in ratios.groupby(["label", "method", "world"], sort=False):
        per_seed = group.groupby("seed")["ratio"].mean().to_numpy()
        point, low, high = mean_ci(per_seed)
        out.append(
            {
                "label": label,
                "method": method,
                "world": world,
                "ratio": point,
                "ci_low": low,
                "ci_high": high,
                "worst_episode": float(group["ratio"].min()),
                "best_episode": float(group["ratio"].max()),
                "objective": float(group["objective"].mean()),
                "optimum": float(group["optimum"].mean()),
                "seeds": len(per_seed),
                "episodes": len(group),
            }
        )
    return pd.DataFrame(out)


def bound_table(ratios: pd.DataFrame) -> pd.DataFrame:
    """Per bound × world: the mean over seeds of each seed's mean bound ÷ optimum and of the
    optimum's share of the bound, each with its interval, and the loosest episode."""
    exact = ratios[ratios["method"] == EXACT]
    out = []
    for column, name in BOUNDS.items():
        if f"{column}_ratio" not in exact:
            continue
        for world, group in exact.groupby("world", sort=False):
            over = group.groupby("seed")[f"{column}_ratio"].mean().to_numpy()
            share = (1.0 / group[f"{column}_ratio"]).groupby(group["seed"]).mean().to_numpy()
            point, low, high = mean_ci(over)
            s_point, s_low, s_high = mean_ci(share)
            out.append(
                {
                    "bound": name,
                    "column": column,
                    "world": world,
                    "over": point,
                    "over_low": low,
                    "over_high": high,
                    "share": s_point,
                    "share_low": s_low,
                    "share_high": s_high,
                    "loosest": float(group[f"{column}_ratio"].max()),
                    "tightest": float(group[f"{column}_ratio"].min()),
                    "seeds": len(over),
                    "episodes": len(group),
                }
            )
    return pd.DataFrame(out)


# ------------------------------------------------------------------------------ claims
def claims(rows: pd.DataFrame) -> list[dict[str, Any]]:
    """The module's claims, from the rows."""
    ratios = episode_ratios(rows)
    if ratios.empty:
        return []
    out: list[dict[str, Any]] = []
    exact = ratios[ratios["method"] == EXACT]
    order = world_order(ratios)
    settings = []
    for world in order:
        mine = exact[exact["world"] == world]
        proven = mine["proven"].astype(bool)
        settings.append(
            record(
                f"{BEYOND_PREFIX}The optimum is proven on every episode ({world})",
                "episodes whose branch and bound finished (its plan is then optimal to 1e-9 "
                "nats), of the world's episodes",
                int(proven.sum()),
                len(mine),
                "confirmed" if proven.all() else "refuted",
                world=world,
                unproven=[
                    f"seed {int(s)}, episode {int(e)}"
                    for s, e in mine.loc[~proven, ["seed", "episode"]].itertuples(index=False)
                ],
            )
        )
    out += settings
    out.append(
        everywhere(
            f"{BEYOND_PREFIX}The optimum is proven on every episode of every world",
            "worlds where every episode's optimum is proven",
            [s["verdict"] for s in settings],
        )
    )
    others = ratios[ratios["method"] != EXACT]
    above = others[others["objective"] > others["optimum"] + ABOVE_TOL]
    out.append(
        record(
            f"{BEYOND_PREFIX}No method's episode scores above the optimum",
            "episodes of any method whose objective exceeds the episode's optimum by more than "
            f"{ABOVE_TOL:g} nats",
            len(above),
            0,
            "confirmed" if above.empty else "refuted",
            episodes=len(others),
            above=[
                f"{lab}: {w}, seed {int(s)}, episode {int(e)}"
                for lab, w, s, e in above[["label", "world", "seed", "episode"]].itertuples(
                    index=False
                )
            ][:20],
        )
    )
    for column, name in BOUNDS.items():  # a bound below an optimum would be no bound
        if f"{column}_ratio" not in exact or exact[f"{column}_ratio"].isna().all():
            continue
        below = exact[exact[column] < exact["optimum"] - ABOVE_TOL]
        out.append(
            record(
                f"{BEYOND_PREFIX}The {name} is never below the optimum",
                f"episodes whose bound lies more than {ABOVE_TOL:g} nats below the proven optimum",
                len(below),
                0,
                "confirmed" if below.empty else "refuted",
                episodes=int(exact[column].notna().sum()),
                below=[
                    f"{w}, seed {int(s)}, episode {int(e)}"
                    for w, s, e in below[["world", "seed", "episode"]].itertuples(index=False)
                ][:20],
            )
        )
    greedy = others[others["method"] == "sspg"]
    if not greedy.empty:
        settings = []
        for world in order:
            group = greedy[greedy["world"] == world]
            worst = float(group["ratio"].min())
            settings.append(
                record(
                    f"{BEYOND_PREFIX}SSPG reaches 1 − 1/e of the optimum on every episode ({world})",
                    "the worst episode's ratio SSPG / optimum",
                    worst,
                    GREEDY_FLOOR,
                    "confirmed" if worst >= GREEDY_FLOOR else "refuted",
                    world=world,
                    episodes=len(group),
                    mean_ratio=float(group["ratio"].mean()),
                )
            )
        out += settings
        out.append(
            everywhere(
                f"{BEYOND_PREFIX}SSPG reaches 1 − 1/e of the optimum on every episode of every "
                "world",
                "worlds where no episode falls below 1 − 1/e",
                [s["verdict"] for s in settings],
            )
        )
    table = setting_table(others)
    planner = table[table["method"] == "rollout"]
    if not planner.empty:
        settings = []
        for world in order:
            r = planner[planner["world"] == world]
            if r.empty:
                continue
            r = r.iloc[0]
            settings.append(
                record(
                    f"{BEYOND_PREFIX}Rollout is within 5% of the optimum on average ({world})",
                    "mean over seeds of each seed's mean per-episode ratio rollout / optimum",
                    r["ratio"],
                    ROLLOUT_SHARE,
                    verdict_of(r["ci_low"], r["ci_high"], ROLLOUT_SHARE),
                    world=world,
                    ci_low=r["ci_low"],
                    ci_high=r["ci_high"],
                    interval=CI_LABEL,
                    worst_episode_ratio=r["worst_episode"],
                    seeds=int(r["seeds"]),
                    episodes=int(r["episodes"]),
                )
            )
        out += settings
        out.append(
            everywhere(
                f"{BEYOND_PREFIX}Rollout is within 5% of the optimum on average in every world",
                "worlds where the interval of the mean ratio lies above 0.95",
                [s["verdict"] for s in settings],
            )
        )
    bounds = bound_table(ratios)
    for name in dict.fromkeys(bounds["bound"]) if len(bounds) else []:
        settings = []
        for r in bounds[bounds["bound"] == name].itertuples():
            settings.append(
                record(
                    f"{BEYOND_PREFIX}The {name} is within {BOUND_TARGET:.2f}× of the optimum "
                    f"on average ({r.world})",
                    "mean over seeds of each seed's mean optimum / bound (the optimum's share "
                    "of the bound)",
                    r.share,
                    1.0 / BOUND_TARGET,
                    verdict_of(r.share_low, r.share_high, 1.0 / BOUND_TARGET),
                    world=r.world,
                    ci_low=r.share_low,
                    ci_high=r.share_high,
                    interval=CI_LABEL,
                    bound_over_optimum=r.over,
                    loosest_episode=r.loosest,
                    seeds=int(r.seeds),
                    episodes=int(r.episodes),
                )
            )
        out += settings
        out.append(
            everywhere(
                f"{BEYOND_PREFIX}The {name} is within {BOUND_TARGET:.2f}× of the optimum on "
                "average in every world",
                f"worlds where the interval of the optimum's share lies above 1/{BOUND_TARGET:.2f}",
                [s["verdict"] for s in settings],
            )
        )
    return out


# ----------------------------------------------------------------------------- figures
def figures(rows: pd.DataFrame) -> Drawn:
    """The ratio to the optimum against the world (a line per method, the episodes as faint
    points), and each bound over the optimum per world."""
    ratios = episode_ratios(rows)
    if ratios.empty:
        return []
    order = world_order(ratios)
    x_of = {w: i for i, w in enumerate(order)}
    others = ratios[ratios["method"] != EXACT]
    table = setting_table(others)
    labels_ = list(dict.fromkeys(table["label"]))
    fig, ax = plt.subplots(figsize=(max(8.0, 1.6 * len(order) + 3.0), 5.6))
    step = 0.5 / max(len(labels_), 1)
    for k, label in enumerate(labels_):
        style = style_of(label)
        shift = (k - (len(labels_) - 1) / 2) * step
        episodes = others[others["label"] == label]
        ax.scatter(
            episodes["world"].map(x_of) + shift,
            episodes["ratio"],
            s=5,
            color=style.color,
            alpha=0.2,
        )
        sub = table[table["label"] == label].assign(x=lambda f: f["world"].map(x_of))
        sub = sub.sort_values("x")
        ax.errorbar(
            sub["x"] + shift,
            sub["ratio"],
            yerr=[sub["ratio"] - sub["ci_low"], sub["ci_high"] - sub["ratio"]],
            capsize=3,
            ms=6,
            label=label,
            **point_kwargs(style),
        )
    ax.axhline(1.0, color="0.2", lw=1.2, label=f"{label_of(EXACT)} (= 1)")
    ax.axhline(GREEDY_FLOOR, color="0.5", lw=1.0, ls=":", label="1 − 1/e")
    ax.set_xticks(range(len(order)))
    ax.set_xticklabels([_tick(w) for w in order], fontsize=8)
    ax.set_xlim(-0.6, len(order) - 0.4)
    low = float(min(others["ratio"].min(), GREEDY_FLOOR))
    ax.set_ylim(max(0.0, low - 0.05), 1.03)
    ax.set_ylabel("team objective / the episode's optimum")
    ax.set_xlabel("world (smallest first)")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    ax.set_title(
        "Each method against the proven optimum, episode by episode (beyond the paper)\n"
        f"points: episodes; markers: the mean over {int(table['seeds'].max())} seeds of each "
        f"seed's mean; bars: {CI_LABEL}",
        fontsize=10,
    )
    fig.tight_layout()
    drawn: Drawn = [(fig, "optimality")]
    bounds = bound_table(ratios)
    if len(bounds):
        fig2, ax2 = plt.subplots(figsize=(max(7.0, 1.4 * len(order) + 2.5), 4.6))
        exact = ratios[ratios["method"] == EXACT]
        for k, (column, name) in enumerate(BOUNDS.items()):
            if f"{column}_ratio" not in exact:
                continue
            color = plt.get_cmap("tab10")(k)
            ax2.scatter(
                exact["world"].map(x_of) + 0.12 * k,
                exact[f"{column}_ratio"],
                s=6,
                color=color,
                alpha=0.3,
            )
            sub = bounds[bounds["column"] == column].assign(x=lambda f: f["world"].map(x_of))
            sub = sub.sort_values("x")
            ax2.errorbar(
                sub["x"] + 0.12 * k,
                sub["over"],
                yerr=[sub["over"] - sub["over_low"], sub["over_high"] - sub["over"]],
                fmt="o-",
                color=color,
                capsize=3,
                label=name,
            )
        ax2.axhline(1.0, color="0.2", lw=1.2, label="the optimum (= 1)")
        ax2.axhline(BOUND_TARGET, color="0.5", lw=1.0, ls=":", label=f"{BOUND_TARGET:.2f}× target")
        ax2.set_xticks(range(len(order)))
        ax2.set_xticklabels([_tick(w) for w in order], fontsize=8)
        ax2.set_xlim(-0.6, len(order) - 0.4)
        ax2.set_ylabel("certified bound / the episode's optimum")
        ax2.set_xlabel("world (smallest first)")
        ax2.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
        ax2.set_title(
            f"How tight each certified bound is where the optimum is known\nbars: {CI_LABEL}",
            fontsize=10,
        )
        fig2.tight_layout()
        drawn.append((fig2, "optimality_bounds"))
    return drawn


def tables(rows: pd.DataFrame) -> list[tuple[str, pd.DataFrame]]:
    """The ratio table (method × world), the bounds' table, and the solver's proofs per world."""
    from suite.study.tables import number

    ratios = episode_ratios(rows)
    if ratios.empty:
        return []
    table = setting_table(ratios[ratios["method"] != EXACT])
    order = {w: i for i, w in enumerate(world_order(ratios))}
    table = table.assign(x=table["world"].map(order)).sort_values(["x"], kind="stable")
    shown = pd.DataFrame(
        {
            "method": table["label"],
            "world": table["world"],
            "× optimum, seed mean [95% interval]": [
                f"{number(r)} [{number(lo)}, {number(hi)}]"
                for r, lo, hi in zip(table["ratio"], table["ci_low"], table["ci_high"])
            ],
            "worst episode": table["worst_episode"].map(number),
            "objective (nats)": table["objective"].map(number),
            "optimum (nats)": table["optimum"].map(number),
            "seeds × episodes": [
                f"{s} × {e // s}" for s, e in zip(table["seeds"], table["episodes"])
            ],
        }
    )
    out = [("Each method's objective over the proven optimum, episode by episode", shown)]
    bounds = bound_table(ratios)
    if len(bounds):
        out.append(
            (
                "Each certified bound over the optimum",
                pd.DataFrame(
                    {
                        "bound": bounds["bound"],
                        "world": bounds["world"],
                        "bound / optimum [95% interval]": [
                            f"{number(r)} [{number(lo)}, {number(hi)}]"
                            for r, lo, hi in zip(
                                bounds["over"], bounds["over_low"], bounds["over_high"]
                            )
                        ],
                        "loosest episode": bounds["loosest"].map(number),
                        "tightest episode": bounds["tightest"].map(number),
                    }
                ),
            )
        )
    exact = rows[rows["method"] == EXACT]
    if len(exact) and "proof_nodes" in exact:
        teams = exact.groupby(EPISODE).first().reset_index()
        teams["world"] = _worlds(teams)
        proofs = teams.groupby("world", sort=False).agg(
            proven=("proven", "sum"),
            episodes=("proven", "size"),
            median_s=("proof_seconds", "median"),
            max_s=("proof_seconds", "max"),
            median_nodes=("proof_nodes", "median"),
            max_nodes=("proof_nodes", "max"),
        )
        proofs = proofs.reindex([w for w in order if w in proofs.index]).reset_index()
        out.append(
            (
                "The solver's proofs per world (one core)",
                pd.DataFrame(
                    {
                        "world": proofs["world"],
                        "proven": [
                            f"{int(p)} of {int(e)}"
                            for p, e in zip(proofs["proven"], proofs["episodes"])
                        ],
                        "median s": proofs["median_s"].map(number),
                        "max s": proofs["max_s"].map(number),
                        "median nodes": proofs["median_nodes"].map(lambda v: f"{int(v):,}"),
                        "max nodes": proofs["max_nodes"].map(lambda v: f"{int(v):,}"),
                    }
                ),
            )
        )
    return out


CHECK = register_check(
    Check(
        name="optimality",
        kinds=("optimality",),
        claims=claims,
        figures=figures,
        tables=tables,
    )
)
