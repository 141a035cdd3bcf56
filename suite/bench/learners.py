"""Training throughput of every learner, the mean-field VecEnv's, and MF-LSTM-DQN's scaling.

World: 19×19, 7 robots, budget 40% (21 moves), the paper's Fig. 4 setting. Throughput is robot-steps
of training per second (SB3's count), on one core, for each learner's default hyperparameters.
The VecEnv row compares the mean-field VecEnv with 16 worlds (vectorised, and env by env) to one
env's ``step_team`` loop in the same process. The scaling sweep (the paper's Fig. 3) times MF-LSTM-DQN's training episodes on 19×19 with 1, 2, 3,
5, 7 and 10 robots at a fixed 21 moves per robot, and fits a least-squares line.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd

from suite.aggregate import line_fit
from suite.env import EnvConfig, InfoSamplingEnv
from suite.io import write_csv_atomic
from suite.methods import METHODS
from suite.methods import learner as learner_class
from suite.methods.callbacks import PhaseTimer
from suite.vecenv import MeanFieldVecEnv

WORLD = EnvConfig(height=19, width=19, n_robots=7, budget_pct=40.0)
QUICK_WORLD = EnvConfig(height=6, width=6, n_robots=2, budget=5)
SCALING_ROBOTS = (1, 2, 3, 5, 7, 10)
SCALING_BUDGET = 21


def _vecenv_throughput(
    config: EnvConfig, team_steps: int, n_worlds: int, rounds: int = 5
) -> dict[str, float]:
    """Robot-steps per second of one env's ``step_team`` loop, and of the mean-field VecEnv with
    ``n_worlds`` worlds, vectorised (one batched GP step for all worlds) and env by env; the same
    random actions, in this process. The three are timed in turn, ``rounds`` times over, and each
    rate is the median of its rounds: a slow spell of the machine then hits all three alike
    rather than one of them (a single pass gave this ratio anywhere from 2× to 4×)."""
    rng = np.random.default_rng(0)
    n = config.n_robots
    actions = rng.integers(0, 8, size=(team_steps, n_worlds * n))
    env = InfoSamplingEnv(config)
    env.reset_team(0)

    def one_env() -> float:
        start = time.perf_counter()
        for t in range(team_steps):
            if env.timestep == env.budget:
                env.reset_team()
            env.step_team(actions[t, :n])
        return team_steps * n / (time.perf_counter() - start)

    def vecenv(venv: MeanFieldVecEnv) -> float:
        start = time.perf_counter()
        for t in range(team_steps):
            venv.step(actions[t])
        return team_steps * n_worlds * n / (time.perf_counter() - start)

    venvs = {}
    for name, vectorised in (("vectorised", True), ("env_by_env", False)):
        venvs[name] = MeanFieldVecEnv(config, n_worlds=n_worlds, vectorised=vectorised)
        venvs[name].seed(0)
        venvs[name].reset()
    rates: dict[str, list[float]] = {"one_env": [], "vectorised": [], "env_by_env": []}
    for _ in range(rounds):
        rates["one_env"].append(one_env())
        for name, venv in venvs.items():
            rates[name].append(vecenv(venv))
    median = {name: float(np.median(values)) for name, values in rates.items()}
    out = {"one_env_per_s": median["one_env"]}
    for name in venvs:
        out[f"{name}_per_s"] = median[name]
        out[f"{name}_vs_one_env"] = median[name] / median["one_env"]
    return out


def _recurrent_ppo_sb3_defaults(config: EnvConfig, quick: bool) -> dict:
    """RecurrentPPO with sb3-contrib's own default hyperparameters, as a reference row."""
    from sb3_contrib import RecurrentPPO
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.vec_env import VecMonitor

    venv = VecMonitor(MeanFieldVecEnv(config, n_worlds=4))
    model = RecurrentPPO("MlpLstmPolicy", venv, seed=0, device="cpu")
    model.set_logger(Logger(folder=None, output_formats=[]))  # no SB3-<date> temp folder
    timesteps = model.n_steps * venv.num_envs * (1 if quick else 2)
    start = time.perf_counter()
    model.learn(timesteps)
    seconds = time.perf_counter() - start
    return {
        "benchmark": "training_robot_steps",
        "method": "recurrent_ppo_sb3_defaults",
        "robot_steps": model.num_timesteps,
        "seconds": seconds,
        "per_s": model.num_timesteps / seconds,
    }


def run(quick: bool = False, out_dir: str | Path = "results/bench") -> pd.DataFrame:
    """Train each learner briefly, time it, write ``out_dir/learners.csv``; return the table."""
    config = QUICK_WORLD if quick else WORLD
    timesteps = 1_000 if quick else 30_000
    rows = []
    for name in sorted(n for n, cls in METHODS.items() if cls.learns):
        cls = learner_class(name)
        world = config if cls.obs_modes is None else config.replace(obs_mode=cls.obs_modes[0])
        timer = PhaseTimer()
        start = time.perf_counter()
        learner = cls.train(world, timesteps, seed=0, callback=timer)
        seconds = time.perf_counter() - start
        done = int(learner.info["timesteps"])
        rows.append(
            {
                "benchmark": "training_robot_steps",
                "method": name,
                "obs_mode": world.obs_mode,  # a learner that takes only some inputs: its first
                "robot_steps": done,
                "seconds": seconds,
                "per_s": done / seconds,
                # collection (worlds stepped, forward passes) and the rest of learn (updates)
                "collect_seconds": timer.collect_seconds,
                "update_seconds": timer.update_seconds,
                "collect_per_s": done / timer.collect_seconds,
                "n_worlds": int(learner.info["n_worlds"]),
            }
        )
    rows.append(_recurrent_ppo_sb3_defaults(config, quick))
    worlds = 4 if quick else 16
    team_steps = 2 * config.budget_moves if quick else 10 * config.budget_moves
    # the paper's input, and team_gains (ppo_residual's: SSPG planned in every observation)
    for benchmark, world in (
        ("vecenv_robot_steps", config),
        ("vecenv_team_gains_robot_steps", config.replace(obs_mode="team_gains")),
    ):
        vec = _vecenv_throughput(world, team_steps=team_steps, n_worlds=worlds)
        rows.append(
            {
                "benchmark": benchmark,
                "method": "",
                "obs_mode": world.obs_mode,
                "robot_steps": team_steps * worlds * config.n_robots,
                "seconds": np.nan,
                "per_s": vec["vectorised_per_s"],
                "n_worlds": worlds,
                **vec,
            }
        )
    table = pd.DataFrame(rows)
    for key in ("height", "width", "n_robots", "budget_moves"):
        table[key] = getattr(config, key)
    rates = table.set_index("method")["per_s"]
    if "recurrent_ppo" in rates:
        table["vs_recurrent_ppo"] = table["per_s"] / rates["recurrent_ppo"]
    write_csv_atomic(table, Path(out_dir) / "learners.csv")
    scaling = scaling_sweep(quick=quick)
    write_csv_atomic(scaling, Path(out_dir) / "scaling.csv")
    table.attrs["scaling"] = scaling
    return table


def scaling_sweep(quick: bool = False) -> pd.DataFrame:
    """Seconds per MF-LSTM-DQN training episode against the number of robots, with a line fit."""
    from suite.methods.mf_lstm_dqn.algorithm import seconds_per_episode

    robots = (1, 2, 3) if quick else SCALING_ROBOTS
    side, budget, warm, timed = (6, 4, 8, 8) if quick else (19, SCALING_BUDGET, 48, 96)
    rows = []
    for n in robots:
        config = EnvConfig(height=side, width=side, n_robots=n, budget=budget)
        seconds = seconds_per_episode(config, warm, timed, seed=0)
        rows.append(
            {
                "n_robots": n,
                "budget_moves": budget,
                "episodes": timed,
                "seconds_per_episode": seconds,
            }
        )
    table = pd.DataFrame(rows)
    fit = line_fit(table["n_robots"], table["seconds_per_episode"])
    table["slope"], table["intercept"], table["r2"] = fit["slope"], fit["intercept"], fit["r2"]
    table["height"] = table["width"] = side
    return table


def format_table(table: pd.DataFrame) -> str:
    first = table.iloc[0]
    lines = [
        f"world {first.height}×{first.width}, {first.n_robots} robots, {first.budget_moves} moves",
        f"{'benchmark':<24} {'method':<28} {'robot-steps/s':>14} {'collect s':>10} "
        f"{'update s':>9} {'collect /s':>11}",
    ]
    for r in table.itertuples():
        split = (
            f" {r.collect_seconds:>10.1f} {r.update_seconds:>9.1f} {r.collect_per_s:>11.0f}"
            if r.benchmark == "training_robot_steps" and r.method in METHODS
            else ""
        )
        lines.append(f"{r.benchmark:<24} {r.method:<28} {r.per_s:>14.0f}{split}")
    for vec in table[table["benchmark"].str.startswith("vecenv_")].itertuples():
        lines.append(
            f"MeanFieldVecEnv ({vec.obs_mode} input), {int(vec.n_worlds)} worlds: "
            f"{vec.vectorised_per_s:,.0f} robot-steps/s vectorised ({vec.vectorised_vs_one_env:.2f}× "
            f"one env's step_team loop, {vec.one_env_per_s:,.0f}/s), {vec.env_by_env_per_s:,.0f}/s "
            f"env by env ({vec.env_by_env_vs_one_env:.2f}×)"
        )
    if "vs_recurrent_ppo" in table:
        mf = table[table["method"] == "mf_lstm_dqn"]
        if len(mf):
            rates = table.set_index("method")["per_s"]
            lines.append(
                f"mf_lstm_dqn / recurrent_ppo: {mf['vs_recurrent_ppo'].iloc[0]:.1f}×; / recurrent_ppo "
                f"with sb3-contrib defaults: {rates['mf_lstm_dqn'] / rates['recurrent_ppo_sb3_defaults']:.1f}×"
            )
    scaling = table.attrs.get("scaling")
    if scaling is not None:
        lines.append("MF-LSTM-DQN seconds per training episode vs robots (budget fixed per robot):")
        for r in scaling.itertuples():
            lines.append(f"  {r.n_robots:>3} robots  {r.seconds_per_episode * 1e3:8.2f} ms")
        first = scaling.iloc[0]
        lines.append(
            f"  least squares: {first.slope * 1e3:.3f} ms/robot + {first.intercept * 1e3:.3f} ms, "
            f"R² = {first.r2:.4f}"
        )
    return "\n".join(lines)
