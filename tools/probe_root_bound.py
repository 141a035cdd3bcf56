"""A probe (issue 50): the exact solver's root node bound (``suite.strip_bound.walk_bound``: the
walk, slot and top-gain bounds of suite/exact.py at the root) beside the block bound.

    python tools/probe_root_bound.py            # over the optimum, the `optimality` study's episodes
    python tools/probe_root_bound.py --paper    # the comparison's 19×19 world, team budget 40%,
                                                # beside the rollout planner (4 episodes a seed)
"""

import json
import sys
import time

import numpy as np
import pandas as pd

from suite.env import EnvConfig
from suite.strip_bound import walk_bound
from suite.study.table import load_rows


def _starts(paths) -> list[tuple[int, int]]:
    return [tuple(json.loads(p)[0]) for p in paths]


def small_worlds() -> None:
    rows = load_rows("results/optimality")
    exact = rows[rows.method == "exact"].groupby(
        ["height", "n_robots", "budget_moves", "seed", "episode"]
    )
    exact = exact.agg(
        opt=("objective", "first"), block=("upper_bound", "first"), path=("path", list)
    ).reset_index()
    out = []
    for r in exact.itertuples():
        config = EnvConfig(
            height=int(r.height), width=int(r.height), n_robots=int(r.n_robots),
            budget=int(r.budget_moves),
        )  # fmt: skip
        root = walk_bound(config, _starts(r.path))
        world = f"{r.height}x{r.height} {r.n_robots}r"
        out.append((world, r.block / r.opt, root / r.opt, min(root, r.block) / r.opt))
    df = pd.DataFrame(out, columns=["world", "block", "root", "min"])
    print(df.groupby("world", sort=False).agg(["mean", "max"]).round(3).to_string())


def paper_world() -> None:
    rows = load_rows("results/comparison")
    rollout = rows[(rows.method == "rollout") & (rows.budget_pct == 40.0) & (rows.episode < 4)]
    teams = rollout.groupby(["n_robots", "seed", "episode"]).agg(
        obj=("objective", "first"), block=("upper_bound", "first"), path=("path", list)
    )
    print(
        "| robots | rollout | block bound | walk bound | rollout ÷ block | rollout ÷ walk | walk s |"
    )
    print("|---|---|---|---|---|---|---|")
    for n, g in teams.reset_index().groupby("n_robots"):
        config = EnvConfig(height=19, width=19, n_robots=int(n), budget_pct=40.0)
        walks, seconds = [], []
        for r in g.itertuples():
            start = time.perf_counter()
            walks.append(walk_bound(config, _starts(r.path)))
            seconds.append(time.perf_counter() - start)
        w = np.array(walks)
        print(
            f"| {n} | {g.obj.mean():.1f} | {g.block.mean():.1f} | {w.mean():.1f} | "
            f"{(g.obj / g.block).mean():.3f} | {(g.obj.to_numpy() / w).mean():.3f} | "
            f"{np.median(seconds):.3f} |"
        )


if __name__ == "__main__":
    paper_world() if "--paper" in sys.argv[1:] else small_worlds()
