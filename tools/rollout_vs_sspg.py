"""Rollout against SSPG, episode by episode, on the comparison's world (19×19, 40%, random starts).

    python tools/rollout_vs_sspg.py [--robots 3 5 7 10] [--episodes 20] [--seed 0] [--out FILE]

Every method plays the same episodes (``suite.evaluate``: the same start cells per episode). For
each robot count it prints the IQM of the per-episode ratio rollout / SSPG (the registered SSPG,
random tie-breaks) with a 95% percentile-bootstrap interval, the worst episode's ratio, the same
against deterministic SSPG (the rollout's base policy, where the ratio is never below 1), each
method's seconds per episode, and the optimality ratios objective / bound under the greedy-prefix
bound and under ``upper_bound`` (the block bound). ``--out`` writes the per-episode rows (CSV).
"""

from __future__ import annotations

import argparse
import json

import pandas as pd

from suite.bounds import greedy_prefix_bound, upper_bound
from suite.env import EnvConfig
from suite.evaluate import evaluate
from suite.methods import make
from suite.stats import bootstrap_ci, iqm


def episodes_of(config: EnvConfig, episodes: int, seed: int) -> pd.DataFrame:
    """One row per episode: each method's objective and seconds, and the two bounds."""
    methods = {
        "sspg": make("sspg", config),
        "sspg_first": make("sspg", config, tie_break="first"),
        "rollout": make("rollout", config),
    }
    table = None
    for name, method in methods.items():
        rows = evaluate(config, method, episodes, seed)
        team = rows.groupby("episode").agg(
            objective=("objective", "first"),
            seconds=("episode_seconds", "first"),
            path=("path", list),
        )
        if table is None:
            table = pd.DataFrame(index=team.index)
            table["starts"] = [
                tuple(tuple(json.loads(p)[0]) for p in paths) for paths in team["path"]
            ]
        table[name] = team["objective"]
        table[f"{name}_seconds"] = team["seconds"]
    assert table is not None
    table["bound_greedy_prefix"] = [greedy_prefix_bound(config, s) for s in table["starts"]]
    table["bound"] = [upper_bound(config, s) for s in table["starts"]]
    table["n_robots"] = config.n_robots
    return table.reset_index()


def summary(table: pd.DataFrame) -> dict[str, float]:
    ratio = (table["rollout"] / table["sspg"]).to_numpy()
    base = (table["rollout"] / table["sspg_first"]).to_numpy()
    point, low, high = bootstrap_ci(ratio, iqm)
    return {
        "robots": int(table["n_robots"].iloc[0]),
        "episodes": len(table),
        "rollout/sspg IQM": point,
        "low": low,
        "high": high,
        "worst": float(ratio.min()),
        "rollout/sspg_first worst": float(base.min()),
        "rollout s/episode": float(table["rollout_seconds"].mean()),
        "sspg s/episode": float(table["sspg_seconds"].mean()),
        "sspg/bound old": float((table["sspg"] / table["bound_greedy_prefix"]).mean()),
        "rollout/bound old": float((table["rollout"] / table["bound_greedy_prefix"]).mean()),
        "sspg/bound": float((table["sspg"] / table["bound"]).mean()),
        "rollout/bound": float((table["rollout"] / table["bound"]).mean()),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robots", type=int, nargs="+", default=[3, 5, 7, 10])
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", help="write the per-episode rows here (CSV)")
    args = parser.parse_args()
    tables, lines = [], []
    for n in args.robots:
        config = EnvConfig(height=19, width=19, n_robots=n, budget_pct=40.0, starts="random")
        table = episodes_of(config, args.episodes, args.seed)
        tables.append(table)
        lines.append(summary(table))
        print(pd.DataFrame(lines).round(3).to_string(index=False), flush=True)
    if args.out:
        pd.concat(tables, ignore_index=True).to_csv(args.out, index=False)


if __name__ == "__main__":
    main()
