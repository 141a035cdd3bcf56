"""A probe (issue 50): the exact solver's root node bound (tests/test_exact.py's ``_node_bound``: the
walk, slot and top-gain bounds of suite/exact.py at the root) beside the block bound, each over the
proven optimum of every episode of the committed `optimality` study.

    python tools/probe_root_bound.py
"""

import json
import sys

import pandas as pd

sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[1] / "tests"))
from test_exact import _node_bound

from suite.env import EnvConfig
from suite.study.table import load_rows

rows = load_rows("results/optimality")
ex = (
    rows[rows.method == "exact"]
    .groupby(["height", "n_robots", "budget_moves", "seed", "episode"])
    .agg(opt=("objective", "first"), block=("upper_bound", "first"), path=("path", list))
    .reset_index()
)
out = []
for r in ex.itertuples():
    config = EnvConfig(
        height=int(r.height),
        width=int(r.height),
        n_robots=int(r.n_robots),
        budget=int(r.budget_moves),
    )
    starts = [tuple(json.loads(p)[0]) for p in r.path]
    root = _node_bound(config, starts, (), True)
    out.append(
        (
            f"{r.height}x{r.height} {r.n_robots}r",
            r.block / r.opt,
            root / r.opt,
            min(root, r.block) / r.opt,
        )
    )
df = pd.DataFrame(out, columns=["world", "block", "root", "min"])
print(df.groupby("world", sort=False).agg(["mean", "max"]).round(3).to_string())
