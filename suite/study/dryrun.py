"""``python -m suite.study NAME --dry-run``: a study's cells, how many are stored, and a time estimate.

Nothing is written: no folder, no marker, no row. The stored cells are counted with the study's
``CellStore`` (read only), as a run would find them (``--reuse-stale`` counts cells made by other
code as usable, as it would reuse them).

The estimate is a throughput model built from the bench figures of ``python -m suite.bench``, read
from ``RESULTS/bench/`` (``./results/bench`` by default) where a file is present, else from the copy
shipped with the package (``suite/data/bench/``):

- training a learner: the cell's training robot-steps (training episodes × robots × moves per
  robot, or the spec's ``train_timesteps``) at that learner's rate in ``learners.csv`` (robot-steps
  of training per second, measured on the Fig. 4 world: 19×19, 7 robots, 21 moves, one core);
  a convergence cell trains MF-LSTM-DQN for its training episodes, a scaling cell for its warm-up
  and timed episodes;
- evaluating: the cell's evaluation robot-steps (episodes × robots × moves, once per evaluated
  checkpoint) at ``env.csv``'s random-rollout rate, at its SSPG-decision rate for SSPG, or at its
  rollout-decision rate for the rollout planner, taken from the bench world nearest the cell's (by
  grid cells and robots). A rollout decision completes the episode for the whole team over the
  whole grid, so its cost grows with robots × moves per robot × grid cells: the planner's rate is
  scaled from its bench world to the cell's world by that product (an episode has robots × moves
  decisions, so its time grows with the product's square over robots × moves, times the cells;
  measured on one core, 7 robots, budget 40%: 7.7, 36 and 156 s an episode at 19×19, 25×25 and
  32×32, where the scaling predicts 39 and 172 s from the first). Its ``horizon`` and ``width``
  options are not modelled (read it as full rollout).

The rates are taken as constant per robot-step (a larger grid or team costs more per step than its
bench world; ``scaling.csv`` shows a fixed cost per episode that makes small teams dearer). Not
counted: the certified bound of each episode, a learner's policy during evaluation, the start-up of
each worker process (imports and first calls, seconds per worker) and the report, so read the
estimate as a lower bound. Cells run in parallel, so the wall time is the cells' total divided by
``--workers``, never less than the longest cell. A method with no bench figure is named and left
out of the estimate rather than given an invented rate.
"""

from __future__ import annotations

import csv
import math
import os
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from suite.env import EnvConfig
from suite.methods import METHODS
from suite.study.runner import result_folder
from suite.study.spec import StudySpec, cell_key, expand
from suite.study.store import STALE, CellStore

#: the bench figures shipped with the package, used where ``RESULTS/bench`` lacks a file
BENCH_DIR = Path(__file__).resolve().parents[1] / "data" / "bench"
BENCH_FILES = ("learners.csv", "env.csv")


def bench_file(results_dir: str | os.PathLike, name: str) -> Path | None:
    """``RESULTS/bench/NAME`` if present, else the shipped copy, else None."""
    for folder in (Path(results_dir) / "bench", BENCH_DIR):
        if (folder / name).is_file():
            return folder / name
    return None


@dataclass
class Rates:
    """Throughputs of the bench figures, per second."""

    #: learner → robot-steps of training per second (learners.csv)
    train: dict[str, float] = field(default_factory=dict)
    #: bench worlds of env.csv: (height, width, robots) → {"rollout": .., "sspg": .., "planner": ..}
    env: dict[tuple[int, int, int], dict[str, float]] = field(default_factory=dict)
    #: bench world → its moves per robot (env.csv's budget_moves)
    moves: dict[tuple[int, int, int], int] = field(default_factory=dict)
    #: file name → the path it was read from
    sources: dict[str, Path] = field(default_factory=dict)

    def env_rate(self, config: EnvConfig, what: str) -> tuple[float, tuple[int, int, int]] | None:
        """The ``what`` rate ("rollout": random-rollout robot-steps, "sspg" or "planner": the
        rollout method's decisions) of the bench world nearest ``config``."""
        worlds = [w for w, r in self.env.items() if what in r]
        if not worlds:
            return None
        cells, robots = config.height * config.width, config.n_robots

        def distance(w: tuple[int, int, int]) -> float:
            return abs(math.log(w[0] * w[1] / cells)) + abs(math.log(w[2] / robots))

        world = min(worlds, key=distance)
        rate = self.env[world][what]
        if what == "planner" and world in self.moves:  # see the module's docstring
            work = config.n_robots * config.budget_moves * cells
            rate *= world[2] * self.moves[world] * world[0] * world[1] / work
        return rate, world


def load_rates(results_dir: str | os.PathLike) -> Rates:
    """The bench figures (see the module's docstring for where they are read from)."""
    rates = Rates()
    path = bench_file(results_dir, "learners.csv")
    if path is not None:
        rates.sources["learners.csv"] = path
        for row in _rows(path):
            if row.get("benchmark") == "training_robot_steps" and row.get("method"):
                rates.train[row["method"]] = float(row["per_s"])
    path = bench_file(results_dir, "env.csv")
    if path is not None:
        rates.sources["env.csv"] = path
        names = {
            "random_rollout_robot_steps": "rollout",
            "sspg_decisions": "sspg",
            "rollout_decisions": "planner",
        }
        for row in _rows(path):
            if row.get("benchmark") in names:
                world = (int(row["height"]), int(row["width"]), int(row["n_robots"]))
                rates.env.setdefault(world, {})[names[row["benchmark"]]] = float(row["fast_per_s"])
                if row.get("budget_moves"):
                    rates.moves[world] = int(float(row["budget_moves"]))
    return rates


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


@dataclass
class CellCost:
    """The work of one cell and its estimated seconds (None where a bench figure is missing)."""

    train_steps: int
    eval_steps: int
    seconds: float | None
    missing: list[str]


def cell_cost(cell: dict[str, Any], rates: Rates) -> CellCost:
    """Robot-steps of training and evaluation of a cell, and their seconds at the bench rates."""
    config = EnvConfig.from_dict(cell["world"])
    per_episode = config.n_robots * config.budget_moves
    method, kind = cell["method"], cell["kind"]
    train_steps = eval_steps = 0
    if kind == "convergence":
        train_steps = int(cell["train_episodes"]) * per_episode
    elif kind == "scaling":
        train_steps = (int(cell["warmup_episodes"]) + int(cell["timed_episodes"])) * per_episode
    else:
        train = cell.get("train")
        stages = 1
        if train:
            if "timesteps" in train:
                train_steps = int(train["timesteps"])
            else:
                train_steps = int(train["episodes"]) * per_episode
            budget = int(train.get("episodes", train.get("timesteps", 0)))
            stages += sum(int(e) < budget for e in train.get("checkpoints", []))
        eval_steps = stages * int(cell["episodes"]) * per_episode
        for m in cell.get("transfer_to", []):  # the trained policy with other team sizes
            there = config.replace(n_robots=int(m))
            eval_steps += int(cell["episodes"]) * there.n_robots * there.budget_moves
    seconds, missing = 0.0, []
    if train_steps:
        if method in rates.train:
            seconds += train_steps / rates.train[method]
        else:
            missing.append(f"{method} training (learners.csv)")
    if eval_steps:
        what = {"sspg": "sspg", "rollout": "planner"}.get(method, "rollout")
        found = rates.env_rate(config, what)
        if found is not None:
            seconds += eval_steps / found[0]
        else:
            label = {"sspg": "SSPG decisions", "planner": "rollout decisions"}.get(
                what, "evaluation"
            )
            missing.append(f"{label} (env.csv)")
    return CellCost(train_steps, eval_steps, None if missing else seconds, missing)


@dataclass
class Plan:
    """What a run of one study at one scale would do."""

    spec: StudySpec
    quick: bool
    folder: Path
    cells: list[dict[str, Any]]
    #: per cell: None if stored and usable, else why it would run ("missing", "damaged: ...")
    status: list[str | None]
    costs: list[CellCost]

    @property
    def to_run(self) -> list[int]:
        return [i for i, why in enumerate(self.status) if why is not None]

    @property
    def usable(self) -> int:
        return len(self.cells) - len(self.to_run)

    @property
    def stored(self) -> int:
        """Cells with a marker in the store, usable or not."""
        return sum(why != "missing" for why in self.status)

    def seconds(self, workers: int) -> tuple[float, float, float]:
        """(wall, cell total, longest cell) seconds of the cells to run that have a figure."""
        known = [self.costs[i].seconds for i in self.to_run]
        values = [s for s in known if s is not None]
        total = sum(values)
        longest = max(values, default=0.0)
        return max(total / workers, longest), total, longest

    def missing(self) -> Counter[str]:
        """Missing bench figure → cells to run left out of the estimate for it."""
        return Counter(m for i in self.to_run for m in self.costs[i].missing)


def plan(
    spec: StudySpec,
    quick: bool,
    seeds: int | None,
    results_dir: str | os.PathLike,
    reuse_stale: bool = False,
    rates: Rates | None = None,
) -> Plan:
    """The cells of a study, their state in its store and their cost; reads only."""
    rates = rates if rates is not None else load_rates(results_dir)
    cells = expand(spec, quick, seeds)
    folder = result_folder(results_dir, spec.name, quick)
    store = CellStore(folder / "cells", reuse_stale=reuse_stale, create=False)
    status: list[str | None] = []
    for cell in cells:
        why = store.check(cell_key(cell), cell)
        status.append(None if store.usable(why) else why)
    store._verified.clear()  # rows kept for a later read: a dry run reads none
    return Plan(spec, quick, folder, cells, status, [cell_cost(c, rates) for c in cells])


def duration(seconds: float) -> str:
    """Seconds as s, min or h."""
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 90 * 60:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def _counts(values: list[Any]) -> str:
    return ", ".join(f"{k}: {n}" for k, n in sorted(Counter(values).items()))


def format_plan(p: Plan, workers: int) -> str:
    """The dry-run text of one study."""
    scale = "quick" if p.quick else "paper scale"
    lines = [
        f"{p.spec.name} ({p.spec.figure or 'no figure'}, {scale}): {len(p.cells)} cells in "
        f"{p.folder}; {p.usable} stored and usable, {len(p.to_run)} to run",
    ]
    unusable = Counter(
        "made by other code" if why.startswith(STALE) else why.split(":")[0]
        for why in p.status
        if why is not None and why != "missing"
    )
    if unusable:
        lines.append(f"  stored but run again: {_counts(list(unusable.elements()))}")
    lines.append(f"  kinds (cells): {_counts([c['kind'] for c in p.cells])}")
    lines.append(f"  robots (cells): {_counts([c['world']['n_robots'] for c in p.cells])}")
    lines.append(f"  seeds (cells): {_counts([c['seed'] for c in p.cells])}")
    lines.append(f"  inputs (cells): {_counts([c['world']['obs_mode'] for c in p.cells])}")
    header = f"  {'method':<16}{'cells':>7}{'to run':>8}{'train robot-steps':>19}"
    lines.append(header + f"{'eval robot-steps':>18}{'cell time':>11}")
    for method in [m for m in METHODS if any(c["method"] == m for c in p.cells)]:
        mine = [i for i, c in enumerate(p.cells) if c["method"] == method]
        run = [i for i in mine if p.status[i] is not None]
        train = sum(p.costs[i].train_steps for i in run)
        evals = sum(p.costs[i].eval_steps for i in run)
        known = [p.costs[i].seconds for i in run]
        time = (
            "no figure"
            if any(s is None for s in known)
            else duration(sum(s for s in known if s is not None))
        )
        lines.append(f"  {method:<16}{len(mine):>7}{len(run):>8}{train:>19,}{evals:>18,}{time:>11}")
    wall, total, longest = p.seconds(workers)
    lines.append(
        f"  estimated wall time with {workers} worker{'s' if workers != 1 else ''}: "
        f"{duration(wall)} (cell time {duration(total)}, the longest cell {duration(longest)})"
    )
    for what, n in sorted(p.missing().items()):
        lines.append(f"  no bench figure for {what}: {n} cells left out of the estimate")
    return "\n".join(lines)


def format_rates(rates: Rates) -> str:
    """Which bench figures the estimate used, and from where."""
    lines = []
    for name in BENCH_FILES:
        source = rates.sources.get(name)
        lines.append(f"bench {name}: {source if source else 'none found'}")
    if any(m in METHODS for m in rates.train):
        lines.append(
            "  training robot-steps/s: "
            + ", ".join(f"{m} {r:,.0f}" for m, r in sorted(rates.train.items()) if m in METHODS)
        )
    for (h, w, n), r in sorted(rates.env.items()):
        parts = [f"{r['rollout']:,.0f} rollout robot-steps/s" if "rollout" in r else ""]
        parts.append(f"{r['sspg']:,.0f} SSPG decisions/s" if "sspg" in r else "")
        lines.append(f"  env {h}×{w}, {n} robots: " + ", ".join(x for x in parts if x))
    return "\n".join(lines)


def dry_run(
    specs: list[StudySpec],
    quick: bool,
    seeds: int | None,
    workers: int,
    results_dir: str | os.PathLike,
    reuse_stale: bool = False,
) -> str:
    """The dry-run report of one or more studies (run one after another, as ``all`` does)."""
    rates = load_rates(results_dir)
    plans = [plan(s, quick, seeds, results_dir, reuse_stale, rates) for s in specs]
    parts = [format_plan(p, workers) for p in plans]
    if len(plans) > 1:
        cells = sum(len(p.cells) for p in plans)
        usable = sum(p.usable for p in plans)
        wall = sum(p.seconds(workers)[0] for p in plans)
        left_out = sum(sum(p.missing().values()) for p in plans)
        note = f"; {left_out} cells without a bench figure left out" if left_out else ""
        parts.append(
            f"all {len(plans)} studies: {cells} cells, {usable} stored and usable, "
            f"{cells - usable} to run; estimated wall time {duration(wall)} with {workers} "
            f"worker{'s' if workers != 1 else ''}{note}"
        )
    parts.append(format_rates(rates))
    parts.append(
        "dry run: nothing written. The estimate counts robot-steps at the bench rates only (not the "
        "bounds, policy inference or worker start-up): a lower bound; see --help"
    )
    return "\n\n".join(parts)
