"""``python -m suite.study NAME --dry-run``: a study's cells, how many are stored, and a time estimate.

Nothing is written: no folder, no marker, no row. The stored cells are counted with the study's
``CellStore`` (read only), as a run would find them (``--reuse-stale`` counts cells made by other
code as usable, as it would reuse them).

The estimate is a cost model built from the bench figures of ``python -m suite.bench``, read from
``RESULTS/bench/`` (``./results/bench`` by default) where a file is present, else from the copy
shipped with the package (``suite/data/bench/``). Each figure is taken from the bench world
nearest the cell's (by grid cells and robots):

- training a learner (``costs.csv``'s ``train_seconds`` of the nearest bench world: a small world
  and the Fig. 4 grid with 3, 7 and 10 robots; else ``learners.csv``'s rate on the Fig. 4 world):
  a fixed cost (building the model and its worlds) and the cell's training robot-steps at the
  learner's rate; a convergence cell trains MF-LSTM-DQN for its training
  episodes, a scaling cell for its warm-up and timed episodes;
- evaluating (``costs.csv``'s ``eval_robot_steps``, else ``env.csv``): the cell's evaluation
  robot-steps (episodes × robots × moves, once per evaluated checkpoint and per team size it is
  moved to) at the method's own rate, a learner acting with its policy. The rollout planner's rate
  is scaled from its bench world by robots × moves per robot × grid cells (a decision completes
  the episode for the whole team over the whole grid: 7.7, 36 and 156 s an episode at 19×19,
  25×25 and 32×32 with 7 robots, where the scaling predicts 39 and 172 s from the first);
  A cell that also decodes the best of the 8 symmetric starts plays 8 more episodes for each;
  the ``search`` method (8 rollouts an episode) is costed at an eighth of the rollout's rate
  where the bench has no figure of its own;
- the certified bound of every episode (``costs.csv``'s ``bound_seconds``, scaled by the square
  root of grid cells × team moves from the nearest bench world): once per world, seed and
  episode in each worker, since a worker keeps the bounds it computed and every method and input
  of one world, seed and episode share them (``suite.study.runners.bounds``);
- the study: each worker's start-up (``worker_start_seconds``), then the claims, figures and
  report (``finish_seconds``).

Cells run in parallel, so the cells' time is their total divided by ``--workers``, never less
than the longest cell; then the start-up and the finish are added. It is an estimate, not a
bound: the bench worlds are not the cells' worlds, and the machine may be busier or quieter than
when the bench ran. A method with no bench figure is named and left out of the estimate rather
than given an invented rate.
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
from suite.study.keys import cell_key
from suite.study.kinds import kind_of
from suite.study.runner import result_folder
from suite.study.spec import StudySpec, expand, world_line
from suite.study.store import STALE, CellStore

#: the bench figures shipped with the package, used where ``RESULTS/bench`` lacks a file
BENCH_DIR = Path(__file__).resolve().parents[1] / "data" / "bench"
BENCH_FILES = ("learners.csv", "env.csv", "costs.csv")

#: a bench world: (height, width, robots, moves per robot)
World = tuple[int, int, int, int]


def bench_file(results_dir: str | os.PathLike, name: str) -> Path | None:
    """``RESULTS/bench/NAME`` if present, else the shipped copy, else None."""
    for folder in (Path(results_dir) / "bench", BENCH_DIR):
        if (folder / name).is_file():
            return folder / name
    return None


def _distance(world: World, config: EnvConfig) -> float:
    """How far a bench world is from a cell's: by grid cells and robots, on a log scale."""
    return abs(math.log(world[0] * world[1] / config.n_cells)) + abs(
        math.log(world[2] / config.n_robots)
    )


def _nearest(worlds: list[World], config: EnvConfig) -> World | None:
    return min(worlds, key=lambda w: _distance(w, config)) if worlds else None


@dataclass
class Rates:
    """The bench figures: throughputs per second and costs in seconds, by bench world."""

    #: learner → robot-steps of training per second on the Fig. 4 world (learners.csv)
    train: dict[str, float] = field(default_factory=dict)
    #: learner → world → (fixed seconds, robot-steps per second) of training (costs.csv)
    train_costs: dict[str, dict[World, tuple[float, float]]] = field(default_factory=dict)
    #: env.csv's worlds: (height, width, robots) → {"rollout": .., "sspg": .., "planner": ..}
    env: dict[tuple[int, int, int], dict[str, float]] = field(default_factory=dict)
    #: env.csv's world → its moves per robot
    moves: dict[tuple[int, int, int], int] = field(default_factory=dict)
    #: method → world → evaluation robot-steps per second, acting with its policy (costs.csv)
    evaluation: dict[str, dict[World, float]] = field(default_factory=dict)
    #: baseline → world → robot-steps per second of episodes played many at once
    #: (``suite.episodes.play_baseline``, the protocol study's best-of-N; costs.csv)
    play: dict[str, dict[World, float]] = field(default_factory=dict)
    #: world → seconds of one episode's certified bound (costs.csv)
    bound: dict[World, float] = field(default_factory=dict)
    #: seconds each cell costs beyond its work (its world and prior built, its rows sent to the
    #: parent and stored), costs.csv
    cell_overhead: float = 0.0
    #: seconds for a worker to start, and for a study's claims, figures and report: a fixed
    #: part and a part per setting × method (costs.csv)
    worker_start: float = 0.0
    finish: float = 0.0
    finish_per_setting: float = 0.0
    #: file name → the path it was read from
    sources: dict[str, Path] = field(default_factory=dict)

    def env_rate(self, config: EnvConfig, what: str) -> tuple[float, tuple[int, int, int]] | None:
        """The ``what`` rate of env.csv ("rollout": random-rollout robot-steps, "sspg" or
        "planner": the rollout method's decisions) of the bench world nearest ``config``."""
        worlds = [w for w, r in self.env.items() if what in r]
        if not worlds:
            return None
        world = min(worlds, key=lambda w: _distance((w[0], w[1], w[2], 0), config))
        rate = self.env[world][what]
        if what == "planner" and world in self.moves:
            rate *= _planner_scale((*world, self.moves[world]), config)
        return rate, world

    def eval_rate(self, method: str, config: EnvConfig) -> float | None:
        """Evaluation robot-steps per second of ``method`` in ``config``'s world: costs.csv's
        nearest world, else env.csv's rates (random rollout, SSPG or planner decisions)."""
        cls = METHODS.get(method)
        like = getattr(cls, "costed_like", None)
        if like is not None and method not in self.evaluation:  # e.g. the search: 8 rollouts
            other, share = like
            rate = self.eval_rate(other, config)
            return None if rate is None else rate * share
        worlds = self.evaluation.get(method, {})
        world = _nearest(list(worlds), config)
        if world is not None:
            rate = worlds[world]
            planner = bool(getattr(cls, "plans_ahead", False))  # completes episodes over the grid
            return rate * _planner_scale(world, config) if planner else rate
        found = self.env_rate(config, str(getattr(cls, "bench_env", "rollout")))
        return found[0] if found is not None else None

    def play_rate(self, method: str, config: EnvConfig) -> float | None:
        """Robot-steps per second of baseline ``method``'s episodes played many at once in
        ``config``'s world (costs.csv's nearest world), else its evaluation rate."""
        worlds = self.play.get(method, {})
        world = _nearest(list(worlds), config)
        return worlds[world] if world is not None else self.eval_rate(method, config)

    def train_seconds(self, method: str, steps: int, config: EnvConfig) -> float | None:
        """Seconds to train ``method`` for ``steps`` robot-steps in ``config``'s world: the fixed
        cost and rate of costs.csv's nearest world, else learners.csv's rate."""
        worlds = self.train_costs.get(method, {})
        world = _nearest(list(worlds), config)
        if world is not None:
            fixed, rate = worlds[world]
            return fixed + steps / rate
        if method in self.train:
            return steps / self.train[method]
        return None

    def bound_seconds(self, config: EnvConfig) -> float:
        """Seconds of one episode's bound in ``config``'s world: the nearest bench world's,
        scaled by the square root of grid cells × team moves."""
        world = _nearest(list(self.bound), config)
        if world is None:
            return 0.0
        work = config.n_cells * config.robot_steps_per_episode
        return self.bound[world] * math.sqrt(work / (world[0] * world[1] * world[2] * world[3]))


def _planner_scale(world: World, config: EnvConfig) -> float:
    """How much faster the rollout planner decides in ``config``'s world than in ``world``: a
    decision completes the episode for the whole team over the whole grid."""
    work = config.robot_steps_per_episode * config.n_cells
    return world[2] * world[3] * world[0] * world[1] / work


def _world_of(row: dict[str, str]) -> World:
    return (
        int(float(row["height"])),
        int(float(row["width"])),
        int(float(row["n_robots"])),
        int(float(row["budget_moves"])),
    )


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
    path = bench_file(results_dir, "costs.csv")
    if path is not None:
        rates.sources["costs.csv"] = path
        for row in _rows(path):
            kind, method = row.get("benchmark"), row.get("method", "")
            if kind == "bound_seconds":
                rates.bound[_world_of(row)] = float(row["seconds"])
            elif kind == "eval_robot_steps":
                rates.evaluation.setdefault(method, {})[_world_of(row)] = float(row["per_s"])
            elif kind == "play_robot_steps":
                rates.play.setdefault(method, {})[_world_of(row)] = float(row["per_s"])
            elif kind == "train_seconds":
                rates.train_costs.setdefault(method, {})[_world_of(row)] = (
                    float(row["seconds"]),
                    float(row["per_s"]),
                )
            elif kind == "worker_start_seconds":
                rates.worker_start = float(row["seconds"])
            elif kind == "cell_overhead_seconds":
                rates.cell_overhead = float(row["seconds"])
            elif kind == "finish_seconds":
                rates.finish = float(row["seconds"])
            elif kind == "finish_seconds_per_setting":
                rates.finish_per_setting = float(row["seconds"])
    return rates


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


@dataclass
class CellCost:
    """The work of one cell and its estimated seconds (None where a bench figure is missing),
    the certified bounds apart (they are shared between cells: ``Plan.bound_seconds``)."""

    train_steps: int
    eval_steps: int
    seconds: float | None
    missing: list[str]
    #: (the bound's world, seed, episode) of every episode the cell evaluates
    bounds: list[tuple[EnvConfig, int, int]] = field(default_factory=list)


def cell_cost(cell: dict[str, Any], rates: Rates) -> CellCost:
    """Robot-steps of training and evaluation of a cell (what its kind says it computes), and
    their seconds at the bench rates."""
    config = EnvConfig.from_dict(cell["world"])
    method = cell["method"]
    done = kind_of(cell["kind"]).steps(cell, config)
    train_steps, evaluated, played, bounds = done.train, done.evaluated, done.played, done.bounds
    eval_steps = sum(n for _, n in evaluated + played)
    seconds, missing = 0.0, []
    if train_steps:
        found = rates.train_seconds(method, train_steps, config)
        if found is not None:
            seconds += found + _demonstrations(cell, config, rates)
        else:
            missing.append(f"{method} training (learners.csv, costs.csv)")
    for parts, rate_of in ((evaluated, rates.eval_rate), (played, rates.play_rate)):
        for world, robot_steps in parts:
            rate = rate_of(method, world)
            if rate is not None:
                seconds += robot_steps / rate
            elif f"{method} evaluation (costs.csv, env.csv)" not in missing:
                missing.append(f"{method} evaluation (costs.csv, env.csv)")
    seconds += rates.cell_overhead
    return CellCost(train_steps, eval_steps, None if missing else seconds, missing, bounds)


def _imitation_episodes(options: dict[str, Any] | None) -> int:
    """The expert's team episodes a warm start plays: its demonstrations and DAgger rounds."""
    if not isinstance(options, dict):
        return 0
    from suite.methods.imitation import Imitation

    imitation = Imitation.of(options)
    return imitation.episodes + imitation.dagger_rounds * imitation.dagger_episodes


def _demonstrations(cell: dict[str, Any], config: EnvConfig, rates: Rates) -> float:
    """The seconds a warm-started learner's expert (the rollout planner) plays in the cell's
    world, less those its bench figure's fixed cost already holds (played in the bench world)."""
    params = (cell.get("hyperparameters") or {}).get("imitation")
    episodes = _imitation_episodes(params)
    rate = rates.eval_rate("rollout", config)
    if not episodes or rate is None:
        return 0.0
    here = episodes * config.robot_steps_per_episode / rate
    bench = rates.train_costs.get(cell["method"], {})
    world = _nearest(list(bench), config)
    if world is None:
        return here
    default = METHODS[cell["method"]].hyperparameters.get("imitation")  # type: ignore[attr-defined]
    moves = world[3]
    there_config = EnvConfig(height=world[0], width=world[1], n_robots=world[2], budget=moves)
    there_rate = rates.eval_rate("rollout", there_config)
    there = (
        _imitation_episodes(default) * there_config.robot_steps_per_episode / there_rate
        if there_rate
        else 0.0
    )
    return max(here - there, -bench[world][0])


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
    rates: Rates = field(default_factory=Rates)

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

    def bound_seconds(self, workers: int) -> float:
        """Seconds of the certified bounds of the cells to run: each (world, seed, episode) once
        per worker that runs one of its cells (about ``min(workers, its cells)``)."""
        sharing = Counter(b for i in self.to_run for b in set(self.costs[i].bounds))
        return sum(
            min(workers, n) * self.rates.bound_seconds(world)
            for (world, _, _), n in sharing.items()
        )

    def finish_seconds(self) -> float:
        """The claims, figures and report: a fixed part and a part per setting × method (world,
        robots, budget, method, input, variant) of the study."""
        keys = ("height", "width", "lengthscale", "n_robots", "budget", "budget_pct", "obs_mode")
        settings = {
            (c["method"], c.get("variant"), *(c["world"].get(k) for k in keys)) for c in self.cells
        }
        return self.rates.finish + self.rates.finish_per_setting * len(settings)

    def seconds(self, workers: int) -> tuple[float, float, float]:
        """(wall, cell total, longest cell) seconds of the cells to run that have a figure; the
        wall time adds the workers' start-up and the study's finish (claims, figures, report)."""
        known = [self.costs[i].seconds for i in self.to_run]
        values = [s for s in known if s is not None]
        total = sum(values) + self.bound_seconds(workers)
        longest = max(values, default=0.0)
        if not self.to_run:
            return self.rates.worker_start + self.finish_seconds(), 0.0, 0.0
        # the command's own start (imports, as a worker's), the workers' start, the cells, the end
        start = 2 * self.rates.worker_start
        wall = start + max(total / workers, longest) + self.finish_seconds()
        return wall, total, longest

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
    store = CellStore(folder / "cells", reuse_stale=reuse_stale)
    status: list[str | None] = []
    for cell in cells:
        why = store.check(cell_key(cell), cell)
        status.append(None if store.usable(why) else why)
    store._verified.clear()  # rows kept for a later read: a dry run reads none
    return Plan(spec, quick, folder, cells, status, [cell_cost(c, rates) for c in cells], rates)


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
        f"{p.spec.name} ({p.spec.figure or 'beyond the paper'}, {scale}): {len(p.cells)} cells in "
        f"{p.folder}; {p.usable} stored and usable, {len(p.to_run)} to run",
    ]
    unusable = Counter(
        "made by other code" if why.startswith(STALE) else why.split(":")[0]
        for why in p.status
        if why is not None and why != "missing"
    )
    lines.append(world_line(p.spec, p.quick))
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
            "unknown"  # a method with no bench figure: listed below
            if any(s is None for s in known)
            else duration(sum(s for s in known if s is not None))
        )
        lines.append(f"  {method:<16}{len(mine):>7}{len(run):>8}{train:>19,}{evals:>18,}{time:>11}")
    wall, total, longest = p.seconds(workers)
    if p.to_run:
        lines.append(
            f"  certified bounds: {duration(p.bound_seconds(workers))} of cell time; worker "
            f"start-up {duration(p.rates.worker_start)}; claims, figures and report "
            f"{duration(p.finish_seconds())}"
        )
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
    if rates.bound:
        lines.append(
            "  bound seconds: "
            + ", ".join(
                f"{h}×{w} {n} robots {t:.2f}" for (h, w, n, _), t in sorted(rates.bound.items())
            )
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
        "dry run: nothing written. The estimate adds up training, evaluation (policies "
        "included), the certified bounds, worker start-up and the report at the bench figures: "
        "an estimate, not a bound; see --help"
    )
    return "\n\n".join(parts)
