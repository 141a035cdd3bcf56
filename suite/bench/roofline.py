"""The roofline: how close the hot paths come to what this machine computes for their shapes.

Three workloads on the paper's world (19×19, 7 robots, team budget 40%; ``--quick``: 8×8, 3
robots): the learners' VecEnv stepping 16 worlds of the paper's input with random admissible
moves, SSPG played as an evaluation cell plays it (``suite.episodes.evaluate``: a seed's episodes
together), and the rollout planner played the same way. While each runs, every batched product
of the conditioners logs its shape (``suite.gp.batched.PRODUCTS``). From the log:

- ``flops_per_robot_step``: 2·w·r·i·c summed over the products (w worlds of an (r × i) @ (i × c)
  product), per robot-step played (for SSPG and the rollout, per decision). Factorisations,
  solves, gathers and elementwise work are not counted: the products are what the arithmetic is.
- ``gflops``: those flops over the workload's wall time.
- ``product_gflops``: the same flops over the time a batched product of every logged shape takes
  in the same process, timed right after the workload (random operands, the fastest of a few
  repeats per shape): the rate the machine reaches for these shapes, so that thin shapes are not
  blamed on the code.
- ``roofline``: ``gflops`` ÷ ``product_gflops``, the share of the workload's time that its
  products would take at that rate (1.0: nothing but products).
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
import pandas as pd

from suite.env import EnvConfig
from suite.gp import batched

Shape = tuple[int, int, int, int]


@contextmanager
def products() -> Iterator[list[Shape]]:
    """Log the shape of every batched product of the conditioners while the block runs."""
    log: list[Shape] = []
    before, batched.PRODUCTS = batched.PRODUCTS, log
    try:
        yield log
    finally:
        batched.PRODUCTS = before


def flops(log: list[Shape]) -> float:
    """The multiply-adds of the logged products, as flops (2 per multiply-add)."""
    return float(sum(2 * w * r * i * c for w, r, i, c in log))


def product_seconds(log: list[Shape], repeats: int = 3, seed: int = 0) -> float:
    """The time a batched product (w, r, i) @ (w, i, c) of every logged shape takes, each shape
    timed once per distinct shape (the fastest of ``repeats``) and counted as often as logged."""
    rng = np.random.default_rng(seed)
    total = 0.0
    for (w, r, i, c), count in Counter(log).items():
        a, b = rng.standard_normal((w, r, i)), rng.standard_normal((w, i, c))
        best = np.inf
        for _ in range(repeats):
            start = time.perf_counter()
            np.matmul(a, b)
            best = min(best, time.perf_counter() - start)
        total += best * count
    return total


@dataclass(frozen=True)
class Workload:
    """A hot path: ``run()`` plays it and returns how many robot-steps (or decisions) it made."""

    name: str
    unit: str
    run: Callable[[], int]


def workloads(config: EnvConfig, quick: bool) -> list[Workload]:
    """The VecEnv step, SSPG's evaluation and the rollout's evaluation on ``config``."""
    from suite.episodes import evaluate
    from suite.vecenv import MeanFieldVecEnv

    n_worlds, episodes = 16, (2 if quick else 16)

    def vecenv() -> int:
        venv = MeanFieldVecEnv(config.replace(obs_mode="paper"), n_worlds)
        venv.seed(0)
        venv.reset()
        rng = np.random.default_rng(0)
        steps = episodes * config.budget_moves
        for _ in range(steps):
            masks = venv.action_masks()
            venv.step(np.argmax(np.where(masks, rng.random(masks.shape), -1.0), axis=1))
        return steps * venv.num_envs

    def played(method: str, n: int) -> Callable[[], int]:
        def run() -> int:
            evaluate(config, method, n, seed=0)
            return n * config.budget_moves * config.n_robots

        return run

    return [
        Workload("vecenv_step", "robot-steps", vecenv),
        Workload("sspg_evaluation", "decisions", played("sspg", 32)),
        Workload("rollout_evaluation", "decisions", played("rollout", 2 if quick else 8)),
    ]


def measure(workload: Workload) -> dict[str, float | str]:
    """One workload's row: its rate, flops per unit, achieved and product GFLOP/s, roofline."""
    workload.run()  # warm: caches, the prior, BLAS's buffers
    with products() as log:
        start = time.perf_counter()
        count = workload.run()
        seconds = time.perf_counter() - start
    work = flops(log)
    reference = product_seconds(log)
    return {
        "benchmark": workload.name,
        "unit": workload.unit,
        "count": count,
        "seconds": seconds,
        "per_s": count / seconds,
        "flops_per_unit": work / count,
        "gflops": work / seconds / 1e9,
        "product_seconds": reference,
        "product_gflops": work / reference / 1e9 if reference else float("nan"),
        "roofline": reference / seconds,
        "products": len(log),
    }


def run(quick: bool = False) -> pd.DataFrame:
    """The roofline table of the paper's world (``quick``: a small one)."""
    config = (
        EnvConfig(height=8, width=8, n_robots=3, budget_pct=40.0)
        if quick
        else EnvConfig(height=19, width=19, n_robots=7, budget_pct=40.0)
    )
    rows = []
    for workload in workloads(config, quick):
        row = measure(workload)
        rows.append(
            {
                "height": config.height,
                "width": config.width,
                "n_robots": config.n_robots,
                "budget_pct": config.budget_pct,
                **row,
            }
        )
    return pd.DataFrame(rows)


def format_table(table: pd.DataFrame) -> str:
    lines = [
        f"{'benchmark':<20} {'per s':>10} {'flops/unit':>11} {'GFLOP/s':>8} "
        f"{'product GFLOP/s':>16} {'roofline':>9}"
    ]
    for r in table.itertuples():
        lines.append(
            f"{r.benchmark:<20} {r.per_s:>10.0f} {r.flops_per_unit:>11.0f} {r.gflops:>8.2f} "
            f"{r.product_gflops:>16.2f} {r.roofline:>8.0%}"
        )
    return "\n".join(lines)
