"""World throughput: random rollouts, SSPG and rollout decisions, fast core vs a naive reference.

For rollouts and SSPG the naive reference is the paper's description taken literally: every reward
is F(V ∪ {v}) − F(V) with F from direct log-determinants of blocks of the dense Σ
(``suite.gp.reference``). For the rollout planner it is the plain rollout: the env deep-copied for
every candidate move and the episode completed by deterministic SSPG through the env. Each runs in
the same process on fewer steps; the ratio is what the table reports. Rollout decisions are timed
on the same states for both (every fourth timestep of one episode); ``rollout_episode_seconds``
is the whole episode's time.

Beside it, ``roofline.csv`` (``suite.bench.roofline``): the VecEnv step, SSPG's and the rollout's
evaluation, each one's flops counted from the shapes of its products, the GFLOP/s it achieves and
its ``roofline``, that rate over a batched product of the same shapes timed in the same process.
"""

from __future__ import annotations

import copy
import platform
import time
import tracemalloc
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from suite.env import EnvConfig, InfoSamplingEnv
from suite.env.batch import can_vectorise
from suite.gp import reference
from suite.io import write_csv_atomic
from suite.methods import make
from suite.seeding import method_rng

from . import roofline


@dataclass(frozen=True)
class World:
    height: int
    width: int
    n_robots: int
    budget_pct: float
    fast_episodes: int
    naive_steps: int

    @property
    def config(self) -> EnvConfig:
        return EnvConfig(
            height=self.height, width=self.width, n_robots=self.n_robots, budget_pct=self.budget_pct
        )


WORLDS = (World(19, 19, 10, 40.0, 60, 40), World(64, 64, 100, 40.0, 3, 2))
QUICK_WORLDS = (World(8, 8, 3, 40.0, 5, 6), World(12, 12, 6, 40.0, 2, 3))


def _random_rollouts(env: InfoSamplingEnv, episodes: int) -> tuple[int, float]:
    """Robot-steps and seconds of uniformly random rollouts (on-grid or not, as sampled)."""
    rng = np.random.default_rng(0)
    steps, start = 0, time.perf_counter()
    for episode in range(episodes):
        env.reset(seed=episode)
        while env.agents:
            moves = rng.integers(0, 8, size=len(env.agents))
            env.step(dict(zip(env.agents, moves.tolist())))
            steps += env.n_robots
    return steps, time.perf_counter() - start


def _sspg_decisions(env: InfoSamplingEnv, episodes: int) -> tuple[int, float]:
    """Robot decisions and seconds of SSPG (planning and stepping)."""
    method = make("sspg", env.config)
    decisions, start = 0, time.perf_counter()
    for episode in range(episodes):
        obs, _ = env.reset(seed=episode)
        method.reset(env, method_rng(episode))
        while env.agents:
            obs, *_ = env.step(method.act(env, obs))
            decisions += env.n_robots
    return decisions, time.perf_counter() - start


def _plain_rollout_act(env: InfoSamplingEnv) -> dict[str, int]:
    """The plain rollout's team decision: for each robot in order, each on-grid move scored by
    deep-copying the env and completing the episode with deterministic SSPG through it."""
    base = make("sspg", env.config, tie_break="first")
    tol = 1e-12  # the base policy's tie tolerance (sspg's and rollout's default)
    decided: list[int] = []

    def team_move(sim: InfoSamplingEnv, i: int, move: int | None) -> tuple[dict, np.ndarray]:
        # robots before i as decided, robot i by ``move``, the rest greedy; robot i's gains
        actions, gains_i = {}, np.zeros(0)
        with sim.lookahead() as plan:
            for j, agent in enumerate(sim.agents):
                gains, ok = plan.gains(j), plan.targets(j)[1]
                if j == i:
                    gains_i = gains[ok]
                if j < i:
                    action = decided[j]
                elif j == i and move is not None:
                    action = move
                else:
                    action = int(np.argmax(ok & (gains >= gains[ok].max() - tol)))
                plan.place(j, action)
                actions[agent] = action
        return actions, gains_i

    for i in range(env.n_robots):
        moves = np.flatnonzero(env.on_grid(i))
        gains = team_move(env, i, None)[1]
        first = int(np.argmax(gains >= gains.max() - tol))
        order = [first] + [int(m) for m in np.argsort(-gains, kind="stable") if m != first]
        scores = []
        for k in order:
            sim = copy.deepcopy(env)
            obs, *_ = sim.step(team_move(sim, i, int(moves[k]))[0])
            while sim.agents:
                obs, *_ = sim.step(base.act(sim, obs))
            scores.append(float(sim.returns.sum()))
        best = int(np.argmax(scores))
        pick = order[best] if scores[best] > scores[0] + 1e-9 else first
        decided.append(int(moves[pick]))
    return dict(zip(env.agents, decided))


def _rollout_decisions(env: InfoSamplingEnv) -> dict[str, float]:
    """One rollout episode (seconds), and robot decisions per second of the planner and of the
    plain rollout on the same states (every fourth timestep)."""
    method = make("rollout", env.config)
    obs, _ = env.reset(seed=0)
    method.reset(env, method_rng(0))
    fast = plain = episode = 0.0
    decisions = 0
    while env.agents:
        probe = copy.deepcopy(env) if env.timestep % 4 == 0 else None
        if probe is not None:
            tick = time.perf_counter()
            want = _plain_rollout_act(probe)
            plain += time.perf_counter() - tick
        tick = time.perf_counter()
        actions = method.act(env, obs)
        took = time.perf_counter() - tick
        if probe is not None:
            fast += took
            decisions += env.n_robots
            if actions != want:  # the same policy, two implementations
                raise RuntimeError(f"rollout and plain rollout disagree at t={env.timestep}")
        tick = time.perf_counter()
        obs, *_ = env.step(actions)
        episode += took + time.perf_counter() - tick
    return {"decisions": decisions, "fast": fast, "plain": plain, "episode": episode}


def _naive(config: EnvConfig, steps: int, candidates: int) -> tuple[int, float]:
    """``steps`` robot-steps of the naive reference: ``candidates`` direct rewards per step."""
    env = InfoSamplingEnv(config)
    env.reset(seed=0)
    sigma = env.prior_covariance()
    visited = {r * config.width + c for r, c in env.start_cells}
    rng = np.random.default_rng(0)
    start = time.perf_counter()
    for _ in range(steps):
        cells = rng.choice(config.n_cells, size=candidates, replace=False)
        for cell in cells:
            reference.reward(sigma, visited, int(cell), config.reward)
        visited.add(int(cells[0]))
    return steps, time.perf_counter() - start


def _peak_memory_mib(config: EnvConfig) -> float:
    """Peak traced memory (MiB) of building the env and running one random episode."""
    tracemalloc.start()
    env = InfoSamplingEnv(config)
    _random_rollouts(env, 1)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak / 2**20


def run(quick: bool = False, out_dir: str | Path = "results/bench") -> pd.DataFrame:
    """Run the benchmark, write ``out_dir/env.csv`` and return the table."""
    rows = []
    for world in QUICK_WORLDS if quick else WORLDS:
        config = world.config
        env = InfoSamplingEnv(config)
        peak = _peak_memory_mib(config)
        steps, seconds = _random_rollouts(env, world.fast_episodes)
        n_naive, naive_seconds = _naive(config, world.naive_steps, candidates=1)
        decisions, sspg_seconds = _sspg_decisions(env, max(1, world.fast_episodes // 3))
        n_naive_d, naive_d_seconds = _naive(config, max(1, world.naive_steps // 8), candidates=8)
        common = {
            "height": world.height,
            "width": world.width,
            "n_robots": world.n_robots,
            "budget_pct": world.budget_pct,
            "budget_moves": config.budget_moves,
            "reward": config.reward,
            "lengthscale": config.lengthscale,
            "nugget": config.nugget,
            "peak_mib": round(peak, 1),
            "machine": platform.processor() or platform.machine(),
            "python": platform.python_version(),
            "numpy": np.__version__,
        }
        timed = [
            ("random_rollout_robot_steps", steps, seconds, n_naive, naive_seconds),
            ("sspg_decisions", decisions, sspg_seconds, n_naive_d, naive_d_seconds),
        ]
        if can_vectorise(config):  # the rollout planner needs a dense grid
            roll = _rollout_decisions(env)
            n = int(roll["decisions"])
            timed.append(("rollout_decisions", n, roll["fast"], n, roll["plain"]))
            common["rollout_episode_seconds"] = round(roll["episode"], 3)
        for what, n, sec, nn, nsec in timed:
            fast_rate, naive_rate = n / sec, nn / nsec
            rows.append(
                {
                    "benchmark": what,
                    **common,
                    "fast_per_s": fast_rate,
                    "naive_per_s": naive_rate,
                    "speedup": fast_rate / naive_rate,
                    "fast_count": n,
                    "fast_seconds": sec,
                    "naive_count": nn,
                    "naive_seconds": nsec,
                }
            )
    table = pd.DataFrame(rows)
    write_csv_atomic(table, Path(out_dir) / "env.csv")
    roof = roofline.run(quick=quick)
    write_csv_atomic(roof, Path(out_dir) / "roofline.csv")
    table.attrs["roofline"] = roof
    return table


def format_table(table: pd.DataFrame) -> str:
    lines = [
        f"{'world':<22} {'benchmark':<28} {'fast /s':>10} {'naive /s':>10} {'speedup':>9} {'peak MiB':>9}"
    ]
    for r in table.itertuples():
        world = f"{r.height}×{r.width}, {r.n_robots} robots, {r.budget_moves} mv"
        lines.append(
            f"{world:<22} {r.benchmark:<28} {r.fast_per_s:>10.0f} {r.naive_per_s:>10.2f} "
            f"{r.speedup:>8.0f}× {r.peak_mib:>9.1f}"
        )
    if "roofline" in table.attrs:
        roof = table.attrs["roofline"]
        world = roof.iloc[0]
        lines += [
            "",
            f"roofline ({world.height}×{world.width}, {world.n_robots} robots, budget "
            f"{world.budget_pct:g}%): the products' flops over the wall time, against a batched "
            "product of the same shapes timed beside it",
            roofline.format_table(roof),
        ]
    return "\n".join(lines)
