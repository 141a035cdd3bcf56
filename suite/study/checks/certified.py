"""The certified bounds beside the methods: the rows of a study's ``certify`` cells (a method that
``certifies``, such as ``certified_bound``) split from the methods' rows, each episode's best
bound (the least of the block bound every row carries, the strip bound and the walk bound), and
each method's objective over it, with its interval, per robot count and scenario."""

from __future__ import annotations

from typing import Any

import pandas as pd

from suite.aggregate import scenarios
from suite.labels import label_order, labels, learns
from suite.methods import METHODS
from suite.stats import CI_LABEL, mean_ci, verdict_of
from suite.study.claims import BEYOND_PREFIX, everywhere, record

#: what identifies one episode's start cells, whichever method or input played it
EPISODE = [
    "height",
    "width",
    "n_robots",
    "budget_moves",
    "lengthscale",
    "nugget",
    "seed",
    "episode",
]


def certifies(method: str) -> bool:
    """Whether ``method`` is a certified bound, not a player."""
    return bool(getattr(METHODS.get(method), "certifies", False))


def split(rows: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(the methods' rows, the bounds' rows)."""
    mask = rows["method"].map(certifies).astype(bool)
    return rows[~mask].reset_index(drop=True), rows[mask].reset_index(drop=True)


def best_bounds(bounds: pd.DataFrame) -> pd.DataFrame:
    """Per episode (indexed by ``EPISODE``): the block, strip and walk bounds, the best of them
    and the seconds the strip and walk bounds took."""
    keys = [k for k in EPISODE if k in bounds]
    out = bounds.groupby(keys, dropna=False).agg(
        block=("upper_bound", "first"),
        strip=("strip_bound", "min"),
        walk=("walk_bound", "min"),
        certified=("certified_bound", "min"),
        seconds=("bound_seconds", "first"),
    )
    out["best"] = out[["certified", "block"]].min(axis=1)
    return out


def over_best(rows: pd.DataFrame, bounds: pd.DataFrame) -> pd.DataFrame:
    """One row per method × input × episode: its objective over the episode's best bound (and
    over the block bound), with its label and scenario; empty without bounds."""
    if bounds.empty:
        return pd.DataFrame()
    best = best_bounds(bounds)
    rows = rows.assign(label=labels(rows), scenario=scenarios(rows))
    keys = ["method", "label", "obs_mode", "scenario", *[k for k in EPISODE if k in rows]]
    keys += [k for k in ("variant", "decoding") if k in rows]
    teams = rows.groupby(keys, dropna=False).agg(objective=("objective", "first")).reset_index()
    teams.loc[~teams["method"].map(learns), "obs_mode"] = None
    joined = teams.join(best, on=[k for k in EPISODE if k in best.index.names])
    joined = joined.dropna(subset=["best"])
    joined["over_best"] = joined["objective"] / joined["best"]
    joined["over_block"] = joined["objective"] / joined["block"]
    return joined


def ratio_table(ratios: pd.DataFrame) -> pd.DataFrame:
    """Per method × scenario × robots: the mean over seeds of each seed's mean objective over the
    best bound, with its interval, beside the same over the block bound."""
    if ratios.empty:
        return pd.DataFrame()
    out = []
    order = label_order(ratios["label"])
    for (label, scenario, n), group in ratios.groupby(["label", "scenario", "n_robots"]):
        seeds = group.groupby("seed")
        point, low, high = mean_ci(seeds["over_best"].mean().to_numpy())
        out.append(
            {
                "method": label,
                "scenario": scenario,
                "robots": int(n),
                "over_best": point,
                "ci_low": low,
                "ci_high": high,
                "over_block": float(seeds["over_block"].mean().mean()),
                "seeds": seeds.ngroups,
                "episodes": len(group),
            }
        )
    table = pd.DataFrame(out)
    table["order"] = table["method"].map(order.index)
    return table.sort_values(["order", "scenario", "robots"]).drop(columns="order")


def bound_table(bounds: pd.DataFrame) -> pd.DataFrame:
    """Per scenario × robots: the mean block, strip, walk and best bounds, the best over the
    block bound, and the seconds an episode's strip and walk bounds took (median and most)."""
    if bounds.empty:
        return pd.DataFrame()
    best = best_bounds(bounds.assign(scenario=scenarios(bounds)))
    scenario = bounds.assign(scenario=scenarios(bounds)).groupby(best.index.names, dropna=False)
    best = best.join(scenario["scenario"].first()).reset_index()
    out = []
    for (name, n), g in best.groupby(["scenario", "n_robots"], sort=False):
        out.append(
            {
                "scenario": name,
                "robots": int(n),
                "block_bound": float(g["block"].mean()),
                "strip_bound": float(g["strip"].mean()),
                "walk_bound": float(g["walk"].mean()),
                "best_bound": float(g["best"].mean()),
                "best_over_block": float((g["best"] / g["block"]).mean()),
                "seconds_median": float(g["seconds"].median()),
                "seconds_max": float(g["seconds"].max()),
                "episodes": len(g),
            }
        )
    table = pd.DataFrame(out)  # the team budget (the paper's scenario) first
    table["paper"] = ~table["scenario"].str.startswith("team budget")
    table = table.sort_values(["paper", "scenario", "robots"]).drop(columns="paper")
    return table.reset_index(drop=True)


#: the share of the best certified bound the issue asks the rollout to reach
ROLLOUT_TARGET = 0.82


def share_claims(ratios: pd.DataFrame, method: str, target: float) -> list[dict[str, Any]]:
    """``method`` reaches ``target`` of the best certified bound on average, per scenario and
    robot count, and at every one (none without bounds)."""
    if ratios.empty:
        return []
    table = ratio_table(ratios[ratios["method"] == method])
    if table.empty:
        return []
    name = table["method"].iloc[0]
    out = []
    for scenario, group in table.groupby("scenario", sort=False):
        settings = [
            record(
                f"{BEYOND_PREFIX}{name} reaches {target:.2f} of the best certified bound on "
                f"average ({scenario}, {r.robots} robots)",
                "mean over seeds of each seed's mean objective / the least of the block, strip "
                "and walk bounds",
                r.over_best,
                target,
                verdict_of(r.ci_low, r.ci_high, target),
                scenario=scenario,
                robots=int(r.robots),
                ci_low=r.ci_low,
                ci_high=r.ci_high,
                interval=CI_LABEL,
                over_block_bound=r.over_block,
                seeds=int(r.seeds),
                episodes=int(r.episodes),
            )
            for r in group.itertuples()
        ]
        out += settings
        out.append(
            everywhere(
                f"{BEYOND_PREFIX}{name} reaches {target:.2f} of the best certified bound on "
                f"average at every robot count ({scenario})",
                f"robot counts where the interval of the mean share lies above {target:.2f}",
                [s["verdict"] for s in settings],
                scenario=scenario,
            )
        )
    return out


def bound_tables(rows: pd.DataFrame, bounds: pd.DataFrame) -> list[tuple[str, pd.DataFrame]]:
    """The report's tables: each method's objective over the best certified bound (per scenario
    and robots, with its interval), and the bounds with the strip bound's seconds."""
    from suite.study.tables import number

    table = ratio_table(over_best(rows, bounds))
    if table.empty:
        return []
    seeds = f"{int(table['seeds'].max())} seeds × {int(table['episodes'].max() // table['seeds'].max())}"
    out = []
    scenarios_ = sorted(set(table["scenario"]), key=lambda x: (not x.startswith("team"), x))
    for scenario in scenarios_:  # the team budget (the paper's scenario) first
        mine = table[table["scenario"] == scenario]
        wide = mine.assign(
            cell=[
                f"{number(r)} [{number(lo)}, {number(hi)}]"
                for r, lo, hi in zip(mine["over_best"], mine["ci_low"], mine["ci_high"])
            ]
        ).pivot(index="method", columns="robots", values="cell")
        wide = wide.reindex([m for m in dict.fromkeys(mine["method"])])  # the suite's order
        wide.columns = [f"{n} robots" for n in wide.columns]
        out.append(
            (
                f"Each method's objective over the best certified bound, {scenario}: the mean "
                f"over seeds of each seed's mean per-episode ratio [95% interval] ({seeds} "
                "episodes)",
                wide.reset_index(),
            )
        )
    found = bound_table(bounds)
    shown_bounds = pd.DataFrame(
        {
            "scenario": found["scenario"],
            "robots": found["robots"],
            "block bound (nats)": found["block_bound"].map(number),
            "strip bound (nats)": found["strip_bound"].map(number),
            "walk bound (nats)": found["walk_bound"].map(number),
            "best ÷ block": found["best_over_block"].map(number),
            "strip and walk s/episode (median, most)": [
                f"{number(a)}, {number(b)}"
                for a, b in zip(found["seconds_median"], found["seconds_max"])
            ],
            "episodes": found["episodes"],
        }
    )
    return out + [
        (
            "The certified bounds (means over episodes; the best is the least of the block, "
            "strip and walk bounds), and their seconds an episode",
            shown_bounds,
        ),
    ]
