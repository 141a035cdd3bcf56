"""What a study's dry run needs beyond the training rates: the cost of each part of a cell and of
a study, measured on this machine, one core per process (``results/bench/costs.csv``). At paper
scale (not ``--quick``) the bounds, evaluation, batched play and training are measured two at a
time in two worker processes, as a study's two workers run its cells.

- ``bound_seconds``: the certified bound of one episode (``suite.bounds.upper_bound``), the median
  over random start cells, on worlds from 8×8 to 19×19;
- ``eval_robot_steps``: evaluation robot-steps per second of each method, a learner acting with
  its (briefly trained) policy, on a small world (10×10, 3 robots, budget 40%) and on the Fig. 4
  world (19×19, 7 robots, 40%);
- ``play_robot_steps``: robot-steps per second of SSPG (exploring, ε = 0.1) and RW played many
  episodes at once by ``suite.episodes.play_baseline``, as the protocol study's baselines play
  their best-of-N episodes, on the same two worlds;
- ``train_seconds``: each learner's training on each world at two budgets, which gives a fixed
  cost (building the model and its worlds) and a rate (robot-steps per second); on the Fig. 4
  world the budgets (20,000 and 80,000 robot-steps) are long enough that learning has started.
  The Fig. 4 grid is timed with 3, 7 and 10 robots (the comparison's smallest, middle and
  largest teams): a learner's rate per robot-step depends on the team size (an SB3 learner steps
  4 worlds × n robots at once, so DQN and QR-DQN take a gradient step every 4n robot-steps: the
  remade comparison's cells at 3 robots took 2.7× (DQN), 2.1× (QR-DQN) and 1.7× (PPO) as long
  as cells at 7, MF-LSTM-DQN's 0.85×), and the dry run takes the figure of the team nearest a
  cell's;
- ``worker_start_seconds``: a fresh worker process importing what a cell runs;
- ``cell_overhead_seconds``: what a cell costs beyond its work, from a study of trivial cells
  run whole with 2 workers (the start-up of both workers included, spread over its cells);
- ``finish_seconds`` and ``finish_seconds_per_setting``: a study's claims, figures and executed
  report after its cells: a fixed part, and a part per setting × method (the comparison's
  intervals and bootstraps), from two small comparisons.

``suite.study.dryrun`` reads them beside ``learners.csv`` and ``env.csv``.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from suite.bounds import upper_bound
from suite.env import EnvConfig
from suite.env.rules import draw_starts
from suite.episodes import BATCHED_BASELINES, evaluate, play_baseline
from suite.io import write_csv_atomic
from suite.methods import METHODS, Budget
from suite.methods import learner as learner_class

#: the small world quick studies run on, and the Fig. 4 world of the paper-scale ones
SMALL = EnvConfig(height=10, width=10, n_robots=3, budget_pct=40.0)
WORLD = EnvConfig(height=19, width=19, n_robots=7, budget_pct=40.0)
QUICK_SMALL = EnvConfig(height=6, width=6, n_robots=2, budget=4)
#: the worlds each learner's training is timed on at paper scale: the small world, and the Fig. 4
#: grid with the comparison's smallest, middle and largest teams (long budgets on that grid)
TRAIN_WORLDS = (SMALL, WORLD.replace(n_robots=3), WORLD, WORLD.replace(n_robots=10))
#: the worlds the bound is timed on: (side, robots, budget percent)
BOUND_WORLDS = (
    (8, 3, 40.0),
    (10, 3, 40.0),
    (10, 5, 40.0),
    (19, 3, 40.0),
    (19, 7, 40.0),
    (19, 10, 40.0),
)


def _world_columns(config: EnvConfig) -> dict[str, int]:
    return {
        "height": config.height,
        "width": config.width,
        "n_robots": config.n_robots,
        "budget_moves": config.budget_moves,
    }


def bound_rows(quick: bool) -> list[dict]:
    return _bound_rows(BOUND_WORLDS[:2] if quick else BOUND_WORLDS, quick)


def _bound_rows(worlds, quick: bool) -> list[dict]:
    rows = []
    for side, robots, pct in worlds:
        config = EnvConfig(height=side, width=side, n_robots=robots, budget_pct=pct)
        rng = np.random.default_rng(0)
        times = []
        for _ in range(2 if quick else 5):
            cells = draw_starts(config, rng)
            starts = tuple((int(c) // side, int(c) % side) for c in cells)
            start = time.perf_counter()
            upper_bound(config, starts)
            times.append(time.perf_counter() - start)
        rows.append(
            {"benchmark": "bound_seconds", "method": "", "seconds": float(np.median(times))}
            | _world_columns(config)
        )
    return rows


def _trained(name: str, config: EnvConfig, quick: bool):
    """A learner trained briefly on ``config`` (its policy's speed does not depend on how well
    it learned), or the registered name of a method that does not learn."""
    if not METHODS[name].learns:
        return name
    cls = learner_class(name)
    world = config if cls.obs_modes is None else config.replace(obs_mode=cls.obs_modes[0])
    budget = Budget(episodes=2) if cls.trains_in == "episodes" else Budget(robot_steps=256)
    params = dict(getattr(cls, "bench_options", {}))  # a learner's options for a short run
    if "imitation" in cls.hyperparameters:  # a warm start's demonstrations do not change its speed
        params["imitation"] = {**cls.hyperparameters["imitation"], "episodes": 4, "epochs": 1}
    return cls.train(world, budget, seed=0, hyperparameters=params)


def eval_rows(quick: bool) -> list[dict]:
    return [row for task in _eval_tasks(quick) for row in _measure(task)]


def _eval_tasks(quick: bool) -> list[tuple]:
    worlds = (QUICK_SMALL,) if quick else (SMALL, WORLD)
    players = [n for n in sorted(METHODS) if not getattr(METHODS[n], "certifies", False)]
    return [("eval", config, name, quick) for config in worlds for name in players]


def _eval_row(config: EnvConfig, name: str, quick: bool) -> dict:
    cls = METHODS[name]
    world = config if cls.obs_modes is None else config.replace(obs_mode=cls.obs_modes[0])
    method = _trained(name, world, quick)
    # the planners are slow: the search 1 episode, the rollout 4 (a cell's one-off set-up spread
    # as over a cell's episodes, not charged whole to one)
    episodes = 1 if quick or name == "search" else 4
    start = time.perf_counter()
    evaluate(world, method, episodes, seed=1)
    return _rate_row("eval_robot_steps", name, world, time.perf_counter() - start, episodes)


def _rate_row(benchmark: str, name: str, world: EnvConfig, seconds: float, episodes: int) -> dict:
    """A row of robot-steps per second: ``episodes`` whole episodes of ``world`` in ``seconds``."""
    steps = episodes * world.robot_steps_per_episode
    return {
        "benchmark": benchmark,
        "method": name,
        "seconds": seconds,
        "robot_steps": steps,
        "per_s": steps / seconds,
    } | _world_columns(world)


def play_rows(quick: bool) -> list[dict]:
    """SSPG (ε = 0.1) and RW, ``play_baseline``'s batched episodes on each world."""
    return [row for task in _play_tasks(quick) for row in _measure(task)]


def _play_tasks(quick: bool) -> list[tuple]:
    worlds = (QUICK_SMALL,) if quick else (SMALL, WORLD)
    return [("play", config, name, quick) for config in worlds for name in BATCHED_BASELINES]


def _play_row(config: EnvConfig, name: str, quick: bool) -> dict:
    episodes = 4 if quick else 128
    eps = [0.1] * episodes if name == "sspg" else None
    start = time.perf_counter()
    play_baseline(config, name, range(episodes), eps)
    return _rate_row("play_robot_steps", name, config, time.perf_counter() - start, episodes)


def train_rows(quick: bool) -> list[dict]:
    """Each learner on the small world and on the Fig. 4 grid with 3, 7 and 10 robots
    (``TRAIN_WORLDS``) at two budgets: fixed seconds and robot-steps per second
    (``ppo_imitation`` on the small world only: its 64 rollout demonstrations on 19×19 would take
    minutes). On the Fig. 4 grid the budgets are long enough (20,000 and 80,000 robot-steps, or
    150 and 600 episodes) that learning has started and the rate is a paper cell's."""
    return [row for task in _train_tasks(quick) for row in _measure(task)]


def _train_tasks(quick: bool) -> list[tuple]:
    tasks = []
    for config in (QUICK_SMALL,) if quick else TRAIN_WORLDS:
        for name in sorted(n for n, c in METHODS.items() if c.learns):
            if config != SMALL and "imitation" in learner_class(name).hyperparameters:
                continue
            tasks.append(("train", config, name, quick))
    return tasks


def _train_row(config: EnvConfig, name: str, quick: bool) -> dict:
    cls = learner_class(name)
    world = config if cls.obs_modes is None else config.replace(obs_mode=cls.obs_modes[0])
    per_episode = world.robot_steps_per_episode
    long = config.n_cells == WORLD.n_cells and not quick  # the Fig. 4 grid, any team
    if hasattr(cls, "bench_budgets"):  # a learner whose every episode is slow
        budgets = [Budget(episodes=e) for e in cls.bench_budgets]
    elif cls.trains_in == "episodes":
        episodes = (4, 8) if quick else (150, 600) if long else (20, 80)
        budgets = [Budget(episodes=e) for e in episodes]
    else:
        steps = (512, 1024) if quick else (20_000, 80_000) if long else (2000, 8000)
        budgets = [Budget(robot_steps=s) for s in steps]
    options = getattr(cls, "bench_options", None)
    points = []
    for budget in budgets:
        start = time.perf_counter()
        learner = cls.train(world, budget, seed=0, hyperparameters=options)
        seconds = time.perf_counter() - start
        done = int(learner.info.get("timesteps", budget.to_robot_steps(world)))
        points.append((done, seconds))
    (s1, t1), (s2, t2) = points
    per_step = (t2 - t1) / max(s2 - s1, 1)
    if per_step <= 0:  # the longer run was not slower (noise over a large fixed cost): no rate
        per_step = t2 / max(s2, 1)  # of its own, the longer run's average rate
    return {
        "benchmark": "train_seconds",
        "method": name,
        "seconds": max(t1 - s1 * per_step, 0.0),  # fixed: building the model, worlds
        "robot_steps": s2,
        "per_s": 1.0 / per_step,
        "episode_robot_steps": per_episode,
    } | _world_columns(world)


def _bound_tasks(quick: bool) -> list[tuple]:
    return [("bound", world, quick) for world in (BOUND_WORLDS[:2] if quick else BOUND_WORLDS)]


def _measure(task: tuple) -> list[dict]:
    """One measurement: ("bound", world, quick), ("eval" | "play" | "train", config, method,
    quick); its rows."""
    kind, *args = task
    if kind == "bound":
        return _bound_rows([args[0]], args[1])
    return [{"eval": _eval_row, "play": _play_row, "train": _train_row}[kind](*args)]


def _worker() -> None:
    from suite.threads import limit_threads

    limit_threads()


def measure_all(quick: bool) -> list[dict]:
    """The bounds, evaluation, batched play and training figures. At paper scale they are
    measured two at a time in two worker processes, as a study's two workers run its cells side
    by side (one core each: a figure measured alone on an idle machine runs faster than the same
    work in a study); the training first, the longest, so that the pairs stay full."""
    tasks = _train_tasks(quick) + _eval_tasks(quick) + _play_tasks(quick) + _bound_tasks(quick)
    if quick:
        return [row for task in tasks for row in _measure(task)]
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    context = mp.get_context("spawn")
    with ProcessPoolExecutor(2, mp_context=context, initializer=_worker) as pool:
        found = list(pool.map(_measure, tasks))
    order = {"bound_seconds": 0, "eval_robot_steps": 1, "play_robot_steps": 2, "train_seconds": 3}
    rows = [row for rows in found for row in rows]
    return sorted(rows, key=lambda r: order[r["benchmark"]])  # stable: each kind in task order


def worker_start_row() -> dict:
    """A fresh process importing what a worker imports before its first cell."""
    code = "import suite.study.cells, suite.methods, suite.threads; suite.threads.limit_threads()"
    times = []
    for _ in range(3):
        start = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], check=True)
        times.append(time.perf_counter() - start)
    return {"benchmark": "worker_start_seconds", "method": "", "seconds": float(np.median(times))}


def cell_overhead_row(quick: bool, worker_start: float) -> dict:
    """What a cell costs beyond its work: a study of trivial cells (one RW episode on 6×6) run
    whole with 2 workers; the time of its cell phase (less the workers' start) times 2, less the
    cells' own time, per cell."""
    from suite.study.runner import run_study
    from suite.study.spec import load_spec

    seeds = 6 if quick else 20
    spec_text = (
        'kind = "evaluate"\ncheck = "objectives"\n[world]\nheight = 6\nwidth = 6\nbudget = 4\n'
        f'[quick]\nseeds = {seeds}\nepisodes = 1\nrobots = [2, 3]\nmethods = ["rw"]\n'
    )
    with tempfile.TemporaryDirectory() as folder:
        home = Path(folder)
        (home / "studies").mkdir()
        (home / "studies" / "benchcells.toml").write_text(spec_text)
        out = run_study(
            "benchcells",
            quick=True,
            workers=2,
            results_dir=home / "results",
            reports_dir=None,
            progress=False,
            spec=load_spec("benchcells", home / "studies"),
        )
        meta = json.loads((out / "meta.json").read_text())
    phase, inner, cells = (
        meta["wall_seconds_this_run"],
        meta["cell_wall_seconds_total"],
        meta["cells"],
    )
    return {
        "benchmark": "cell_overhead_seconds",
        "method": "",
        "seconds": max(2 * (phase - worker_start) - inner, 0.0) / cells,
        "robot_steps": cells,
    }


def finish_rows() -> list[dict]:
    """Claims, figures and the executed report of two small finished comparisons (cells not
    counted), one with four times the other's settings × methods: a fixed part (the report's
    kernel, the figures' set-up) and a part per setting × method (``robot_steps`` holds their
    count: the comparison's intervals and bootstraps run per setting and method)."""
    small = finish_row(["rw", "sspg"], [2], ["1"])
    large = finish_row(["rw", "sspg", "lawnmower", "rollout"], [2, 3], ["1", "2"])
    per = max(
        (large["seconds"] - small["seconds"]) / (large["robot_steps"] - small["robot_steps"]), 0.0
    )
    base = max(small["seconds"] - per * small["robot_steps"], 0.0)
    return [
        {"benchmark": "finish_seconds", "method": "", "seconds": base, "robot_steps": 0},
        {"benchmark": "finish_seconds_per_setting", "method": "", "seconds": per},
    ]


def finish_row(methods: list[str], robots: list[int], budgets: list[str]) -> dict:
    """Claims, figures and the executed report of a small finished comparison (cells not
    counted); ``robot_steps`` holds its settings × methods."""
    from suite.study.runner import run_study
    from suite.study.spec import load_spec

    spec_text = (
        'kind = "evaluate"\ncheck = "comparison"\nfigure = "bench"\nclaim = "bench"\n'
        "[world]\nheight = 6\nwidth = 6\n"
        f"[quick]\nseeds = 2\nepisodes = 3\nrobots = {robots}\nbudget = [{', '.join(budgets)}]\n"
        f"methods = {json.dumps(methods)}\n"
    )
    with tempfile.TemporaryDirectory() as folder:
        home = Path(folder)
        (home / "studies").mkdir()
        (home / "studies" / "benchfinish.toml").write_text(spec_text)
        spec = load_spec("benchfinish", home / "studies")
        start = time.perf_counter()
        out = run_study(
            "benchfinish",
            quick=True,
            results_dir=home / "results",
            reports_dir=home / "reports",
            progress=False,
            spec=spec,
        )
        total = time.perf_counter() - start
        meta = json.loads((out / "meta.json").read_text())
    return {
        "benchmark": "finish_seconds",
        "method": "",
        "seconds": total - meta["cell_wall_seconds_total"],
        "robot_steps": len(methods) * len(robots) * len(budgets),  # settings × methods
    }


def run(quick: bool = False, out_dir: str | Path = "results/bench") -> pd.DataFrame:
    """Measure every part and write ``out_dir/costs.csv``; returns the table."""
    rows = measure_all(quick)
    start = worker_start_row()
    rows += [start, cell_overhead_row(quick, start["seconds"]), *finish_rows()]
    table = pd.DataFrame(rows)
    for column in ("height", "width", "n_robots", "budget_moves", "robot_steps"):
        table[column] = table[column].astype("Int64")  # integers, blank where not a world's
    write_csv_atomic(table, Path(out_dir) / "costs.csv")
    return table


def format_table(table: pd.DataFrame) -> str:
    lines = []
    for r in table.itertuples():
        world = (
            f"{int(r.height)}×{int(r.width)}, {int(r.n_robots)} robots, {int(r.budget_moves)} moves"
            if not pd.isna(getattr(r, "height", np.nan))
            else ""
        )
        rate = f"{r.per_s:>10,.0f}/s" if not pd.isna(getattr(r, "per_s", np.nan)) else " " * 12
        lines.append(f"{r.benchmark:<22} {r.method:<16} {r.seconds:>9.3f} s {rate}  {world}")
    return "\n".join(lines)
